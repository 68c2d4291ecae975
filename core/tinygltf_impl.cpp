// The one translation unit that compiles tinygltf. Its configuration macros (stb codecs off:
// core/image.h decodes the images) are set for all of lsf_core in core/CMakeLists.txt, so every
// includer sees the same classes. KHR_draco_mesh_compression, the common form of .glb on the
// web, is decoded by asset_gltf.cpp with Debian's Draco, not by tinygltf's decoder (which
// trusts the file's indices).
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
