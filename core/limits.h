// Caps on every size lsf reads from a file (README "Formats", "Size caps"): untrusted files
// (assets and HDRIs from the web, weights from a colleague) must not be able to exhaust memory.
//
// A count a file gives (vertices, indices, pixels, tensor elements, bytes of JSON) is checked,
// before anything is allocated for it, against the bytes the file really holds (a count of
// fixed-size records must fit in the bytes left; a compressed image may expand at most
// kMaxImageSamplesPerByte times) and against its cap here. So a small file cannot make lsf
// allocate much more than its own size, and no file can make it allocate more than the caps
// allow. Each failure is an lsf::Error naming the file, the count and the cap.
#pragma once

#include <cstdint>

namespace lsf {

// Any file read whole (meshes, weights, checkpoints, prepared assets, JSON); only regular
// files are read (a FIFO or a device would block or never end).
inline constexpr uint64_t kMaxFileBytes = uint64_t(4) << 30;

// JSON text: a file, a header, a glTF's JSON chunk. Deeper nesting would overflow the stack
// in the recursive walks over a parsed tree (lsf's configs nest 5 levels).
inline constexpr uint64_t kMaxJsonBytes = uint64_t(64) << 20;
inline constexpr int kMaxJsonDepth = 64;

// Meshes, as loaded (after de-indexing OBJ corners, before welding).
inline constexpr int64_t kMaxVertices = int64_t(1) << 25;   // 33.5 M
inline constexpr int64_t kMaxTriangles = int64_t(1) << 26;  // 67.1 M

// Images read (HDRIs, textures, references) and rendered (a camera's width x height).
inline constexpr int kMaxImageSide = 1 << 16;
inline constexpr int64_t kMaxImagePixels = int64_t(1) << 28;  // 16384 x 16384
inline constexpr int kMaxImageChannels = 64;                  // AOV files have about 20
// A compressed image (PNG, JPEG, EXR, HDR) may decode to at most
// kImageSamplesAnyFile + kMaxImageSamplesPerByte x (file bytes) samples (pixels x channels).
// Deflate expands 8-bit data at most ~1032 times, so a flat 4096^2 normal map fits; a 1-KB
// file that claims a 16K x 16K image does not.
inline constexpr int64_t kImageSamplesAnyFile = int64_t(1) << 22;
inline constexpr int64_t kMaxImageSamplesPerByte = 4096;

// Networks: elements of one tensor, parameters of a whole model (64 MB of f32; a checkpoint's
// config builds its model before the state is matched against it).
inline constexpr int64_t kMaxTensorElements = int64_t(1) << 24;
inline constexpr int64_t kMaxModelParameters = int64_t(1) << 24;
// Pixels per training step (a config's batch_rows): each row is a batch row of features.
inline constexpr int64_t kMaxBatchRows = int64_t(1) << 20;

}  // namespace lsf
