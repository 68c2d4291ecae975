// glTF 2.0 reader (tinygltf) and writer (own JSON + GLB container), and the PNG encoder of its
// textures.
//
// Reading: the default scene's node hierarchy is walked and every TRIANGLES primitive is
// transformed to world space and merged into one Mesh. Image bytes are kept undecoded by
// tinygltf (custom loader) and decoded by core/image.h decode_image, so external files, data
// URIs and GLB buffer views take the same path (and the same checks) and a missing file becomes
// an lsf::Error naming the glTF file and the image URI.
// Writing: JSON is produced with nlohmann::json and read back by tinygltf in the tests, so the
// round trip checks our writer against an independent parser.
#include "core/asset.h"

#include "core/asset_internal.h"
#include "core/bytes.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/json.h"
#include "core/limits.h"

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <spdlog/spdlog.h>
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <map>
#include <optional>
#include <set>

namespace lsf {
namespace fs = std::filesystem;
using nlohmann::json;

// ---- texture encoding ----

namespace detail {

std::vector<uint8_t> encode_png(const Image& image, bool srgb, const std::string& where) {
    if (image.empty() || image.channels <= 0) fail(where, "cannot write an empty texture");
    const int c = image.channels == 1 || image.channels == 3 || image.channels == 4
                      ? image.channels
                      : std::min(image.channels, 3);
    std::vector<uint8_t> px(size_t(image.pixel_count()) * c);
    for (int64_t i = 0; i < image.pixel_count(); ++i)
        for (int k = 0; k < c; ++k) {
            float v = image.pixels[i * image.channels + k];
            if (!std::isfinite(v)) v = 0.0f;
            v = std::clamp(v, 0.0f, 1.0f);
            if (srgb && k < 3) v = srgb_encode(v);  // alpha stays linear
            px[i * c + k] = uint8_t(std::lround(v * 255.0f));
        }
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput writer(bytes);
    auto out = OIIO::ImageOutput::create("texture.png");
    if (!out) fail(where, "no PNG writer: {}", OIIO::geterror());
    out->set_ioproxy(&writer);
    const OIIO::ImageSpec spec(image.width, image.height, c, OIIO::TypeDesc::UINT8);
    if (!out->open("texture.png", spec) || !out->write_image(OIIO::TypeDesc::UINT8, px.data()) ||
        !out->close())
        fail(where, "cannot encode PNG: {}", out->geterror());
    return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

}  // namespace detail

namespace {

// ---- reading ----

// Whether a bufferView's bytes lie inside a buffer of `size` bytes; offset and length are the
// file's, so their sum is never formed (it could wrap around into a small number that passes).
bool view_fits(const tinygltf::BufferView& bv, size_t size) {
    return bv.byteOffset <= size && bv.byteLength <= size - bv.byteOffset;
}

// tinygltf image callback: keep the encoded bytes; decoding happens in texture_image().
// `model` is the model being loaded: tinygltf hands over an image's bufferView without checking
// that the view lies inside its buffer, so a hostile offset or length pointed past it (a heap
// overflow, found by fuzzing); the buffers are loaded before the images, so it is checked here.
bool keep_image_bytes(tinygltf::Image* image, const int index, std::string* err, std::string*, int,
                      int, const unsigned char* bytes, int size, void* model) {
    if (image->bufferView >= 0) {
        const auto& m = *static_cast<const tinygltf::Model*>(model);
        const tinygltf::BufferView& bv = m.bufferViews[size_t(image->bufferView)];
        const std::vector<unsigned char>& data = m.buffers[size_t(bv.buffer)].data;
        if (!view_fits(bv, data.size()) ||
            bv.byteLength > size_t(std::numeric_limits<int>::max())) {
            if (err)
                *err += fmt::format(
                    "images[{}]: bufferView {} ({} bytes at offset {}) exceeds "
                    "its buffer ({} bytes)\n",
                    index, image->bufferView, bv.byteLength, bv.byteOffset, data.size());
            return false;
        }
    }
    image->image.assign(bytes, bytes + size);
    image->as_is = true;
    return true;
}

json to_json(const tinygltf::Value& v) {
    switch (v.Type()) {
        case tinygltf::BOOL_TYPE: return v.Get<bool>();
        case tinygltf::INT_TYPE: return v.Get<int>();
        case tinygltf::REAL_TYPE: return v.Get<double>();
        case tinygltf::STRING_TYPE: return v.Get<std::string>();
        case tinygltf::ARRAY_TYPE: {
            json a = json::array();
            for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(to_json(v.Get(int(i))));
            return a;
        }
        case tinygltf::OBJECT_TYPE: {
            json o = json::object();
            for (const std::string& k : v.Keys()) o[k] = to_json(v.Get(k));
            return o;
        }
        default: return nullptr;
    }
}

std::string percent_decode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && std::isxdigit((unsigned char)s[i + 1]) &&
            std::isxdigit((unsigned char)s[i + 2])) {
            out.push_back(char(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
            i += 2;
        } else {
            out.push_back(s[i]);
        }
    }
    return out;
}

const char* const kSupportedExtensions[] = {"KHR_draco_mesh_compression", "KHR_mesh_quantization",
                                            "KHR_texture_transform"};

// A bounds-checked view of an accessor's elements.
struct AccessorView {
    const uint8_t* data = nullptr;
    size_t count = 0;
    size_t stride = 0;
    int component_type = 0;
    int components = 0;
    bool normalized = false;
};

// `max_count`: the cap on the accessor's elements (core/limits.h).
AccessorView view_accessor(const tinygltf::Model& model, int index, const std::string& file,
                           size_t max_count) {
    const std::string where = fmt::format("{}:accessors[{}]", file, index);
    if (index < 0 || size_t(index) >= model.accessors.size())
        fail(file, "accessor {} does not exist ({} accessors)", index, model.accessors.size());
    const tinygltf::Accessor& a = model.accessors[index];
    if (a.sparse.isSparse) fail(where, "sparse accessors are not supported");
    if (a.bufferView < 0 || size_t(a.bufferView) >= model.bufferViews.size())
        fail(where, "bufferView {} does not exist", a.bufferView);
    const tinygltf::BufferView& bv = model.bufferViews[a.bufferView];
    if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size())
        fail(where, "buffer {} does not exist", bv.buffer);
    const tinygltf::Buffer& buffer = model.buffers[bv.buffer];
    const int comps = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    const int comp_size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (comps <= 0 || comp_size <= 0) fail(where, "invalid type or componentType");
    const size_t elem = size_t(comps) * comp_size;
    const size_t stride = bv.byteStride ? bv.byteStride : elem;
    if (stride < elem)
        fail(where, "byteStride {} is smaller than the element size {}", stride, elem);
    if (a.count > max_count) fail(where, "{} elements exceed the limit of {}", a.count, max_count);
    // Offsets, lengths and the count are the file's: every sum and product is checked without
    // overflowing, so a huge value cannot wrap around into a small one that passes.
    const size_t length = bv.byteLength;
    const bool elements_fit =
        a.count == 0 || (a.byteOffset <= length && elem <= length - a.byteOffset &&
                         a.count - 1 <= (length - a.byteOffset - elem) / stride);
    if (!view_fits(bv, buffer.data.size()) || !elements_fit)
        fail(where,
             "{} elements of {} bytes do not fit in bufferView {} ({} bytes at offset {}) "
             "or its buffer ({} bytes)",
             a.count, elem, a.bufferView, bv.byteLength, bv.byteOffset, buffer.data.size());
    AccessorView v;
    v.data = buffer.data.data() + bv.byteOffset + a.byteOffset;
    v.count = a.count;
    v.stride = stride;
    v.component_type = a.componentType;
    v.components = comps;
    v.normalized = a.normalized;
    return v;
}

// Reads one component as float: FLOAT directly; normalized integers mapped to [0,1] / [-1,1]
// (glTF 2.0 section 3.11); other integers as their value (KHR_mesh_quantization: the node
// transform dequantizes them).
float read_component(const uint8_t* p, int type, bool normalized) {
    switch (type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
            float f;
            std::memcpy(&f, p, 4);
            return f;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0f : float(*p);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
            uint16_t s;
            std::memcpy(&s, p, 2);
            return normalized ? s / 65535.0f : float(s);
        }
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
            const int8_t b = int8_t(*p);
            return normalized ? std::max(b / 127.0f, -1.0f) : float(b);
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
            int16_t s;
            std::memcpy(&s, p, 2);
            return normalized ? std::max(s / 32767.0f, -1.0f) : float(s);
        }
        default: return 0.0f;
    }
}

// What an attribute may be stored as: float always; the integer forms KHR_mesh_quantization
// adds (POSITION and TEXCOORD any 8/16-bit integer, NORMAL / TANGENT normalized signed ones).
enum class Quantized { None, Any, NormalizedSigned };

template <int N>
std::vector<Eigen::Matrix<float, N, 1>> read_floats(const tinygltf::Model& model, int index,
                                                    const std::string& file, const char* what,
                                                    Quantized allowed) {
    const AccessorView v = view_accessor(model, index, file, size_t(kMaxVertices));
    const std::string where = fmt::format("{}:accessors[{}] ({})", file, index, what);
    if (v.components != N)
        fail(where, "expected {} components per element, got {}", N, v.components);
    const int type = v.component_type;
    const bool is_float = type == TINYGLTF_COMPONENT_TYPE_FLOAT;
    const bool small_int =
        type == TINYGLTF_COMPONENT_TYPE_BYTE || type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
        type == TINYGLTF_COMPONENT_TYPE_SHORT || type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    const bool signed_normalized = v.normalized && (type == TINYGLTF_COMPONENT_TYPE_BYTE ||
                                                    type == TINYGLTF_COMPONENT_TYPE_SHORT);
    const bool ok = is_float || (allowed == Quantized::Any && small_int) ||
                    (allowed == Quantized::NormalizedSigned && signed_normalized);
    if (!ok)
        fail(where, "expected {} components, got componentType {}{}",
             allowed == Quantized::None               ? "float"
             : allowed == Quantized::NormalizedSigned ? "float or normalized byte / short"
                                                      : "float or 8 / 16-bit integer",
             type, v.normalized ? " (normalized)" : "");
    const int comp_size = tinygltf::GetComponentSizeInBytes(uint32_t(type));
    std::vector<Eigen::Matrix<float, N, 1>> out(v.count);
    for (size_t i = 0; i < v.count; ++i)
        for (int k = 0; k < N; ++k)
            out[i][k] = read_component(v.data + i * v.stride + k * comp_size, type, v.normalized);
    return out;
}

std::vector<uint32_t> read_indices(const tinygltf::Model& model, int index,
                                   const std::string& file) {
    const AccessorView v = view_accessor(model, index, file, 3 * size_t(kMaxTriangles));
    const std::string where = fmt::format("{}:accessors[{}] (indices)", file, index);
    if (v.components != 1) fail(where, "indices must be SCALAR");
    std::vector<uint32_t> out(v.count);
    for (size_t i = 0; i < v.count; ++i) {
        const uint8_t* p = v.data + i * v.stride;
        switch (v.component_type) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: out[i] = *p; break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                uint16_t s;
                std::memcpy(&s, p, 2);
                out[i] = s;
                break;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: std::memcpy(&out[i], p, 4); break;
            default: fail(where, "indices must be unsigned byte, short or int");
        }
    }
    return out;
}

Eigen::Matrix4d node_local_transform(const tinygltf::Node& node) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    if (node.matrix.size() == 16) {
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) m(r, c) = node.matrix[c * 4 + r];  // column-major
        return m;
    }
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    if (node.translation.size() == 3)
        t.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
    if (node.rotation.size() == 4)  // glTF quaternion order is (x, y, z, w)
        t.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1],
                                    node.rotation[2])
                     .normalized());
    if (node.scale.size() == 3)
        t.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
    return t.matrix();
}

// KHR_draco_mesh_compression of one primitive, decoded here with Debian's Draco rather than by
// tinygltf, whose decoder takes the file's bufferView, buffer, accessor and attribute ids
// unchecked and dereferences an attribute the Draco mesh does not have.
class DracoPrimitive {
public:
    DracoPrimitive(const tinygltf::Model& model, const tinygltf::Value& extension,
                   const std::string& where)
        : where_(where + ": extensions.KHR_draco_mesh_compression") {
        const json j = to_json(extension);
        JsonObject r(j, where_, "{\"bufferView\": index, \"attributes\": {...}}");
        int view = -1;
        r.integer("bufferView", view, kRequired);
        if (view < 0 || size_t(view) >= model.bufferViews.size())
            fail(r.field("bufferView"), "bufferView {} does not exist", view);
        const json& attributes = r.require("attributes");
        if (!attributes.is_object())
            fail(r.field("attributes"), "expected an object, got {}", json_excerpt(attributes));
        for (const auto& [name, id] : attributes.items()) {
            if (!id.is_number_integer() || id.get<int64_t>() < 0 || id.get<int64_t>() > INT32_MAX)
                fail(r.field("attributes") + "." + name, "expected a Draco attribute id, got {}",
                     json_excerpt(id));
            ids_[name] = id.get<int>();
        }
        const tinygltf::BufferView& bv = model.bufferViews[size_t(view)];
        if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size())
            fail(where_, "bufferView {}: buffer {} does not exist", view, bv.buffer);
        const std::vector<unsigned char>& data = model.buffers[size_t(bv.buffer)].data;
        if (!view_fits(bv, data.size()))
            fail(where_, "bufferView {} ({} bytes at offset {}) exceeds its buffer ({} bytes)",
                 view, bv.byteLength, bv.byteOffset, data.size());
        draco::DecoderBuffer in;
        in.Init(reinterpret_cast<const char*>(data.data() + bv.byteOffset), bv.byteLength);
        draco::Decoder decoder;
        auto decoded = decoder.DecodeMeshFromBuffer(&in);
        if (!decoded.ok())
            fail(where_, "cannot decode the Draco mesh: {}", decoded.status().error_msg_string());
        mesh_ = std::move(decoded).value();
        if (mesh_->num_points() > uint64_t(kMaxVertices) ||
            mesh_->num_faces() > uint64_t(kMaxTriangles))
            fail(where_, "{} points and {} faces exceed the limits of {} and {}",
                 mesh_->num_points(), mesh_->num_faces(), kMaxVertices, kMaxTriangles);
    }

    bool has(const std::string& name) const { return ids_.count(name) > 0; }

    // The attribute's value at every point, as float.
    template <int N>
    std::vector<Eigen::Matrix<float, N, 1>> attribute(const std::string& name) const {
        const draco::PointAttribute* a = mesh_->GetAttributeByUniqueId(uint32_t(ids_.at(name)));
        if (!a)
            fail(where_, "attributes.{}: the Draco mesh has no attribute {}", name, ids_.at(name));
        if (a->num_components() != N)
            fail(where_, "attributes.{}: {} components, expected {}", name,
                 int(a->num_components()), N);
        const uint32_t points = mesh_->num_points();
        if (!a->is_mapping_identity() && a->indices_map_size() < points)
            fail(where_, "attributes.{}: {} mapped points of {}", name, a->indices_map_size(),
                 points);
        std::vector<Eigen::Matrix<float, N, 1>> out(points);
        for (draco::PointIndex i(0); i < points; ++i) {
            const draco::AttributeValueIndex v = a->mapped_index(i);
            if (v.value() >= a->size() || !a->ConvertValue<float>(v, out[i.value()].data()))
                fail(where_, "attributes.{}: point {} has no value", name, i.value());
        }
        return out;
    }

    std::vector<uint32_t> indices() const {
        std::vector<uint32_t> out(size_t(mesh_->num_faces()) * 3);
        for (draco::FaceIndex f(0); f < mesh_->num_faces(); ++f)
            for (int k = 0; k < 3; ++k) out[size_t(f.value()) * 3 + k] = mesh_->face(f)[k].value();
        return out;
    }
    size_t points() const { return mesh_->num_points(); }

private:
    std::string where_;
    std::map<std::string, int> ids_;
    std::unique_ptr<draco::Mesh> mesh_;
};

struct Primitive {
    Mesh mesh;
    bool has_normals = false, has_uvs = false, has_tangents = false;
    int material = -1;
};

Primitive read_primitive(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                         const Eigen::Matrix4d& world, const std::string& file,
                         const std::string& where) {
    Primitive out;
    Mesh& mesh = out.mesh;
    auto attr = [&](const char* name) {
        auto it = prim.attributes.find(name);
        return it == prim.attributes.end() ? -1 : it->second;
    };
    const int pos = attr("POSITION");
    if (pos < 0) fail(where, "primitive has no POSITION attribute");
    std::optional<DracoPrimitive> draco;
    if (const auto e = prim.extensions.find("KHR_draco_mesh_compression");
        e != prim.extensions.end())
        draco.emplace(model, e->second, where);
    // An attribute the Draco extension names comes from its mesh, any other from its accessor.
    auto floats = [&]<int N>(const char* name, Quantized allowed) {
        return draco && draco->has(name) ? draco->attribute<N>(name)
                                         : read_floats<N>(model, attr(name), file, name, allowed);
    };
    mesh.positions = floats.operator()<3>("POSITION", Quantized::Any);
    const size_t n = mesh.positions.size();
    auto same_count = [&](size_t count, const char* name) {
        if (count != n) fail(where, "{} has {} elements, POSITION has {}", name, count, n);
    };
    if (attr("NORMAL") >= 0) {
        mesh.normals = floats.operator()<3>("NORMAL", Quantized::NormalizedSigned);
        same_count(mesh.normals.size(), "NORMAL");
        out.has_normals = true;
    }
    if (attr("TEXCOORD_0") >= 0) {
        mesh.uvs = floats.operator()<2>("TEXCOORD_0", Quantized::Any);
        same_count(mesh.uvs.size(), "TEXCOORD_0");
        out.has_uvs = true;
    }
    if (attr("TANGENT") >= 0) {
        mesh.tangents = floats.operator()<4>("TANGENT", Quantized::NormalizedSigned);
        same_count(mesh.tangents.size(), "TANGENT");
        out.has_tangents = true;
    }
    // Non-finite positions pass through: finalize_mesh removes them with their triangles.

    std::vector<uint32_t> idx;
    if (draco) {
        idx = draco->indices();
    } else if (prim.indices >= 0) {
        idx = read_indices(model, prim.indices, file);
    } else {
        idx.resize(n);
        for (size_t i = 0; i < n; ++i) idx[i] = uint32_t(i);
    }
    // Strips and fans as lists, in the orders of glTF 2.0 ("Primitive topology"): strip triangle
    // i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}) and fan triangle i is (v_{i+1}, v_{i+2}, v_0), so the
    // winding is the list's. A strip's degenerate joining triangles go with finalize_mesh's
    // clean-up.
    const int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (!draco && (mode == TINYGLTF_MODE_TRIANGLE_STRIP || mode == TINYGLTF_MODE_TRIANGLE_FAN)) {
        if (idx.size() < 3)
            fail(where, "{} indices: a triangle {} needs at least 3", idx.size(),
                 mode == TINYGLTF_MODE_TRIANGLE_STRIP ? "strip" : "fan");
        std::vector<uint32_t> list;
        list.reserve((idx.size() - 2) * 3);
        for (size_t i = 0; i + 2 < idx.size(); ++i) {
            if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)
                list.insert(list.end(), {idx[i], idx[i + 1 + i % 2], idx[i + 2 - i % 2]});
            else
                list.insert(list.end(), {idx[i + 1], idx[i + 2], idx[0]});
        }
        idx = std::move(list);
    }
    if (idx.size() % 3 != 0) fail(where, "{} indices is not a multiple of 3", idx.size());
    mesh.triangles.resize(idx.size() / 3);
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const uint32_t i = idx[t * 3 + k];
            if (i >= n) fail(where, "triangle {}: index {} out of range ({} vertices)", t, i, n);
            mesh.triangles[t][k] = int(i);
        }

    // World transform: points by M, normals by the inverse transpose, tangents by M. A mirror
    // (det < 0) flips the winding, and the tangent frame's handedness with it.
    const Eigen::Matrix3d m3 = world.topLeftCorner<3, 3>();
    const Eigen::Vector3d tr = world.topRightCorner<3, 1>();
    const double det = m3.determinant();
    if (!(std::abs(det) > 0.0) || !std::isfinite(det)) fail(where, "node transform is singular");
    const Eigen::Matrix3d normal_m = m3.inverse().transpose();
    for (Vec3f& p : mesh.positions) p = (m3 * p.cast<double>() + tr).cast<float>();
    for (Vec3f& nn : mesh.normals) {
        const Eigen::Vector3d v = normal_m * nn.cast<double>();
        nn = v.norm() > 0 ? Vec3f(v.normalized().cast<float>()) : Vec3f::Zero();
    }
    for (Vec4f& t : mesh.tangents) {
        Eigen::Vector3d v = m3 * t.head<3>().cast<double>();
        if (v.norm() > 0) v.normalize();
        t = Vec4f(float(v.x()), float(v.y()), float(v.z()), det < 0 ? -t.w() : t.w());
    }
    if (det < 0)
        for (Vec3i& t : mesh.triangles) std::swap(t[1], t[2]);
    out.material = prim.material;
    return out;
}

// KHR_texture_transform of one texture reference: uv' = T(offset) R(rotation) S(scale) uv,
// with R = [cos sin; -sin cos] (the extension's definition, v pointing down the image).
struct UvTransform {
    Eigen::Matrix<double, 2, 3> m = Eigen::Matrix<double, 2, 3>::Identity();
    bool operator==(const UvTransform& o) const { return m.isApprox(o.m, 1e-12); }
    bool identity() const { return *this == UvTransform{}; }
};

UvTransform uv_transform(const tinygltf::ExtensionMap& extensions, const std::string& where) {
    UvTransform out;
    const auto it = extensions.find("KHR_texture_transform");
    if (it == extensions.end()) return out;
    const json j = to_json(it->second);
    const std::string at = where + ".extensions.KHR_texture_transform";
    auto numbers = [&](const char* key, std::vector<double> def) {
        if (!j.contains(key)) return def;
        const json& v = j[key];
        const bool ok =
            v.is_number()
                ? def.size() == 1
                : v.is_array() && v.size() == def.size() &&
                      std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); });
        if (!ok)
            fail(at + "." + key, "expected {} number{}", def.size(), def.size() > 1 ? "s" : "");
        std::vector<double> r =
            v.is_number() ? std::vector<double>{v.get<double>()} : v.get<std::vector<double>>();
        for (double x : r)
            if (!std::isfinite(x)) fail(at + "." + key, "expected finite numbers");
        return r;
    };
    const std::vector<double> offset = numbers("offset", {0.0, 0.0});
    const std::vector<double> scale = numbers("scale", {1.0, 1.0});
    const double r = numbers("rotation", {0.0})[0];
    if (j.contains("texCoord") && j["texCoord"] != 0)
        spdlog::warn("{}.texCoord: only TEXCOORD_0 is read", at);
    Eigen::Matrix2d rot;
    rot << std::cos(r), std::sin(r), -std::sin(r), std::cos(r);
    out.m.leftCols<2>() = rot * Eigen::Vector2d(scale[0], scale[1]).asDiagonal();
    out.m.col(2) = Eigen::Vector2d(offset[0], offset[1]);
    return out;
}

// The one UV set carries one transform: the baseColor texture's (else the normal map's, else
// metallicRoughness'). Applied to the primitive's UVs so every texture and every UV-space cache
// sees the transformed coordinates; a texture with another transform is warned about.
void apply_uv_transform(const tinygltf::Model& model, int material, Mesh& mesh,
                        const std::string& file) {
    if (material < 0 || size_t(material) >= model.materials.size() || mesh.uvs.empty()) return;
    const tinygltf::Material& mat = model.materials[size_t(material)];
    const std::string where = fmt::format("{}:materials[{}]", file, material);
    const auto& pbr = mat.pbrMetallicRoughness;
    std::vector<std::pair<const char*, UvTransform>> slots;
    if (pbr.baseColorTexture.index >= 0)
        slots.emplace_back("baseColorTexture",
                           uv_transform(pbr.baseColorTexture.extensions,
                                        where + ".pbrMetallicRoughness.baseColorTexture"));
    if (mat.normalTexture.index >= 0)
        slots.emplace_back("normalTexture",
                           uv_transform(mat.normalTexture.extensions, where + ".normalTexture"));
    if (pbr.metallicRoughnessTexture.index >= 0)
        slots.emplace_back("metallicRoughnessTexture",
                           uv_transform(pbr.metallicRoughnessTexture.extensions,
                                        where + ".pbrMetallicRoughness.metallicRoughnessTexture"));
    if (slots.empty() || slots.front().second.identity()) {
        for (size_t k = 1; k < slots.size(); ++k)
            if (!slots[k].second.identity())
                spdlog::warn("{}: {} has a KHR_texture_transform the {} has not; it is ignored",
                             where, slots[k].first, slots.front().first);
        return;
    }
    for (size_t k = 1; k < slots.size(); ++k)
        if (!(slots[k].second == slots.front().second))
            spdlog::warn("{}: {} and {} have different KHR_texture_transforms; the {}'s is used",
                         where, slots.front().first, slots[k].first, slots.front().first);
    const Eigen::Matrix<double, 2, 3>& m = slots.front().second.m;
    for (Vec2f& uv : mesh.uvs) uv = (m.leftCols<2>() * uv.cast<double>() + m.col(2)).cast<float>();
}

// tinygltf's file access for external buffers and images, through read_file_bytes: regular files
// of bounded size only (a URI may name a FIFO or a device), and nothing is ever written.
bool gltf_file_exists(const std::string& path, void*) {
    std::error_code ec;
    return fs::is_regular_file(path, ec);
}
std::string gltf_expand_path(const std::string& path, void*) { return path; }
bool gltf_read_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                    void*) {
    try {
        *out = read_file_bytes(path);
        return true;
    } catch (const Error& e) {
        if (err) *err += std::string(e.what()) + "\n";
        return false;
    }
}
bool gltf_write_file(std::string* err, const std::string& path, const std::vector<unsigned char>&,
                     void*) {
    if (err) *err += path + ": lsf's glTF reader writes no file\n";
    return false;
}

// A GLB's JSON chunk, once the file's chunk layout (glTF 2.0, "Binary glTF Layout") is checked:
// tinygltf checks the BIN chunk's length against the file without the chunk's own 8-byte header,
// so a chunk claiming up to 8 bytes more than the file holds was read past its end.
std::string_view glb_json_chunk(const std::vector<uint8_t>& bytes, const std::string& file) {
    ByteReader r(bytes, file + ": GLB");
    r.get_bytes(4, "magic");
    // glTF 1.0's binary form (KHR_binary_glTF) has another header after the magic: its length
    // check would name the wrong problem.
    if (const uint32_t version = r.get<uint32_t>("version"); version != 2)
        fail(file, "GLB version {}: lsf reads glTF 2.0 (version 2){}", version,
             version == 1 ? "; glTF 1.0 binary files (KHR_binary_glTF) are not supported: convert "
                            "the file to glTF 2.0 first (Blender, gltf-pipeline)"
                          : "");
    const uint32_t length = r.get<uint32_t>("length");
    if (length > bytes.size())
        fail(file, "GLB length: {} bytes, but the file holds {}", length, bytes.size());
    const uint32_t json_length = r.get<uint32_t>("JSON chunk length");
    r.get<uint32_t>("JSON chunk type");
    const std::span<const uint8_t> text = r.get_bytes(json_length, "JSON chunk");
    const uint64_t json_end = 20 + uint64_t(json_length);
    if (json_end > length)
        fail(file, "GLB JSON chunk: ends at byte {}, past the GLB length {}", json_end, length);
    if (json_end < length) {
        if (json_end + 8 > length)
            fail(file, "GLB BIN chunk: its 8-byte header does not fit in the GLB length {}",
                 length);
        const uint32_t bin_length = r.get<uint32_t>("BIN chunk length");
        if (json_end + 8 + uint64_t(bin_length) > length)
            fail(file, "GLB BIN chunk: {} bytes from byte {}, past the GLB length {}", bin_length,
                 json_end + 8, length);
    }
    return {reinterpret_cast<const char*>(text.data()), text.size()};
}

// The problem with a file whose asset.version is `version`; empty for glTF 2.x.
std::string gltf_version_problem(const std::string& version) {
    // "2" alone is not the specification's "major.minor", but a writer that emits it means 2.0.
    if (version == "2" || version.rfind("2.", 0) == 0) return {};
    return fmt::format(
        "asset.version: \"{}\"; lsf reads glTF 2.0: convert the file to glTF 2.0 first "
        "(Blender, gltf-pipeline)",
        version);
}

// Why a file tinygltf refused cannot be read, when the reason is its glTF version: glTF 2.0
// requires "asset": {"version": "2.x"}, and a glTF 1.0 file (objects keyed by id, "asset"
// optional) is another format. Empty when the version is not the problem.
std::string gltf_text_version_problem(std::string_view text) {
    const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return {};
    const auto it = j.find("asset");
    const json* version =
        it != j.end() && it->is_object() && it->contains("version") ? &(*it)["version"] : nullptr;
    if (!version || !version->is_string())
        return "asset.version: missing; glTF 2.0 requires it (\"2.0\"), so this is likely a "
               "glTF 1.0 file, which lsf does not read: convert it to glTF 2.0 first (Blender, "
               "gltf-pipeline)";
    return gltf_version_problem(version->get<std::string>());
}

// The JSON tinygltf will parse: the whole text, or a GLB's JSON chunk.
std::string_view gltf_json_text(const std::vector<uint8_t>& bytes, bool binary,
                                const std::string& file) {
    if (!binary) return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
    return glb_json_chunk(bytes, file);
}

// tinygltf without its Draco decoder (which lsf replaces, DracoPrimitive) wants every
// primitive's indices accessor to have a bufferView, and a Draco primitive's has none: its
// indices are in the Draco mesh, where lsf reads them. So tinygltf is given the file with those
// primitives' "indices" left out (a GLB with its JSON chunk rebuilt); nothing for other files.
// `text` is the file's JSON (gltf_json_text).
std::optional<std::vector<uint8_t>> without_draco_indices(const std::vector<uint8_t>& bytes,
                                                          bool binary, std::string_view text,
                                                          const std::string& file) {
    if (text.find("KHR_draco_mesh_compression") == std::string_view::npos) return std::nullopt;
    json j = parse_json(text, file);
    bool changed = false;
    if (j.is_object() && j.contains("meshes") && j["meshes"].is_array())
        for (json& mesh : j["meshes"])
            if (mesh.is_object() && mesh.contains("primitives") && mesh["primitives"].is_array())
                for (json& prim : mesh["primitives"])
                    if (prim.is_object() && prim.contains("extensions") &&
                        prim["extensions"].is_object() &&
                        prim["extensions"].contains("KHR_draco_mesh_compression"))
                        changed |= prim.erase("indices") > 0;
    if (!changed) return std::nullopt;
    std::string dumped = j.dump();
    if (!binary) return std::vector<uint8_t>(dumped.begin(), dumped.end());
    while (dumped.size() % 4) dumped += ' ';  // chunks are 4-byte aligned, JSON padded by spaces
    const size_t rest = 20 + text.size();     // the chunks after the JSON chunk, as they are
    ByteWriter w;
    w.put_bytes(bytes.data(), 8);  // magic, version
    w.put<uint32_t>(uint32_t(20 + dumped.size() + (bytes.size() - rest)));
    w.put<uint32_t>(uint32_t(dumped.size()));
    w.put_bytes("JSON", 4);
    w.put_bytes(dumped.data(), dumped.size());
    w.put_bytes(bytes.data() + rest, bytes.size() - rest);
    return std::vector<uint8_t>(w.bytes().begin(), w.bytes().end());
}

Image texture_image(const tinygltf::Model& model, int texture, const fs::path& path,
                    const char* slot, bool srgb) {
    const std::string file = path.string();
    if (texture < 0 || size_t(texture) >= model.textures.size())
        fail(file, "{} texture {} does not exist ({} textures)", slot, texture,
             model.textures.size());
    const int source = model.textures[texture].source;
    if (source < 0 || size_t(source) >= model.images.size())
        fail(fmt::format("{}:textures[{}]", file, texture), "image {} does not exist", source);
    const tinygltf::Image& img = model.images[source];
    const bool data_uri = img.uri.rfind("data:", 0) == 0;
    const std::string label = !img.uri.empty() && !data_uri ? "'" + img.uri + "'"
                              : img.bufferView >= 0
                                  ? fmt::format("in bufferView {}", img.bufferView)
                                  : "(embedded)";
    if (img.image.empty()) {
        if (!img.uri.empty() && !data_uri) {
            const fs::path resolved = path.parent_path() / percent_decode(img.uri);
            if (!fs::exists(resolved))
                fail(file, "{} texture: image file '{}' not found (images[{}], looked for {})",
                     slot, img.uri, source, resolved.string());
            fail(file, "{} texture: cannot read image file '{}' (images[{}])", slot, img.uri,
                 source);
        }
        fail(file, "{} texture: images[{}] {} has no data", slot, source, label);
    }
    // baseColor is sRGB-encoded when stored as integers; normal / metallicRoughness are data.
    ImageLoadOptions options;
    options.linearize_8bit = srgb;
    return decode_image(
        img.image, fmt::format("{}: {} texture images[{}] {}", file, slot, source, label), options);
}

void read_material(const tinygltf::Model& model, int index, const fs::path& path, Asset& asset) {
    const std::string file = path.string();
    if (index < 0) return;  // glTF default material; lsf defaults stand
    if (size_t(index) >= model.materials.size())
        fail(file, "material {} does not exist ({} materials)", index, model.materials.size());
    const tinygltf::Material& mat = model.materials[index];
    const std::string where = fmt::format("{}:materials[{}]", file, index);
    const auto& pbr = mat.pbrMetallicRoughness;
    Material m = asset.material;
    if (pbr.baseColorFactor.size() >= 3) {
        for (int k = 0; k < 3; ++k) {
            const double f = pbr.baseColorFactor[k];
            if (!(f >= 0.0 && f <= 1.0))
                fail(where + ".pbrMetallicRoughness.baseColorFactor",
                     "expected values in [0, 1], got {}", f);
            m.albedo[k] = float(f);
        }
    }
    if (!(pbr.roughnessFactor >= 0.0 && pbr.roughnessFactor <= 1.0))
        fail(where + ".pbrMetallicRoughness.roughnessFactor", "expected a value in [0, 1], got {}",
             pbr.roughnessFactor);
    m.roughness = float(pbr.roughnessFactor);
    const json extras = to_json(mat.extras);
    if (extras.is_object() && extras.contains("lsf"))
        m = material_from_json(extras["lsf"], m, where + ".extras.lsf");
    asset.material = m;

    auto check_texcoord = [&](int texcoord, const char* slot) {
        if (texcoord != 0)
            spdlog::warn("{}: {} texture uses TEXCOORD_{}; only TEXCOORD_0 is read", where, slot,
                         texcoord);
    };
    if (pbr.baseColorTexture.index >= 0) {
        check_texcoord(pbr.baseColorTexture.texCoord, "baseColor");
        asset.albedo_map =
            texture_image(model, pbr.baseColorTexture.index, path, "baseColor", true);
    }
    if (mat.normalTexture.index >= 0) {
        check_texcoord(mat.normalTexture.texCoord, "normal");
        if (mat.normalTexture.scale != 1.0)
            spdlog::warn("{}: normalTexture.scale {} is ignored", where, mat.normalTexture.scale);
        asset.normal_map = texture_image(model, mat.normalTexture.index, path, "normal", false);
    }
    if (pbr.metallicRoughnessTexture.index >= 0) {
        check_texcoord(pbr.metallicRoughnessTexture.texCoord, "metallicRoughness");
        asset.metallic_roughness_map = texture_image(model, pbr.metallicRoughnessTexture.index,
                                                     path, "metallicRoughness", false);
    }
}

}  // namespace

namespace detail {

Asset load_gltf(const fs::path& path) {
    const std::string file = path.string();
    std::vector<uint8_t> bytes = read_file_bytes(path);
    tinygltf::TinyGLTF loader;
    tinygltf::Model model;
    loader.SetImageLoader(&keep_image_bytes, &model);
    loader.SetFsCallbacks(
        {&gltf_file_exists, &gltf_expand_path, &gltf_read_file, &gltf_write_file, nullptr});
    std::string err, warn;
    const std::string base_dir = fs::absolute(path).parent_path().string();
    const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    if (bytes.size() > std::numeric_limits<unsigned int>::max()) fail(file, "file is too large");
    // tinygltf converts extras and extensions recursively: nesting is capped before it parses.
    const std::string_view text = gltf_json_text(bytes, binary, file);
    check_json_text(text, file);
    if (auto rebuilt = without_draco_indices(bytes, binary, text, file))
        bytes = std::move(*rebuilt);
    const bool ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                                         unsigned(bytes.size()), base_dir)
                           : loader.LoadASCIIFromString(&model, &err, &warn,
                                                        reinterpret_cast<const char*>(bytes.data()),
                                                        unsigned(bytes.size()), base_dir);
    auto trim = [](std::string s) {
        while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
        for (char& c : s)
            if (c == '\n') c = ';';
        return s;
    };
    if (!warn.empty()) spdlog::debug("{}: tinygltf: {}", file, trim(warn));
    if (!ok) {
        // `text` viewed the bytes before a Draco rebuild replaced them.
        const std::string why = gltf_text_version_problem(gltf_json_text(bytes, binary, file));
        if (!why.empty()) fail(file, "{}", why);
        fail(file, "cannot parse {}: {}", binary ? "GLB" : "glTF", trim(err.empty() ? warn : err));
    }
    // tinygltf reads a glTF 1.0 file that has an asset object as far as it can.
    if (const std::string why = gltf_version_problem(model.asset.version); !why.empty())
        fail(file, "{}", why);

    // A required extension changes what the data means: reading on without it would give a
    // wrong mesh, not a degraded one. Draco (DracoPrimitive), the quantized attribute types and
    // the UV transforms are read here.
    for (const std::string& ext : model.extensionsRequired)
        if (std::find(std::begin(kSupportedExtensions), std::end(kSupportedExtensions), ext) ==
            std::end(kSupportedExtensions))
            fail(file + ":extensionsRequired",
                 "glTF extension {} is not supported (lsf reads KHR_draco_mesh_compression, "
                 "KHR_mesh_quantization and KHR_texture_transform)",
                 ext);

    // Roots: the default scene (or the first), else every node that is nobody's child.
    std::vector<int> roots;
    if (!model.scenes.empty()) {
        const int s = model.defaultScene >= 0 && size_t(model.defaultScene) < model.scenes.size()
                          ? model.defaultScene
                          : 0;
        roots = model.scenes[s].nodes;
    } else {
        std::vector<bool> child(model.nodes.size(), false);
        for (const auto& nd : model.nodes)
            for (int c : nd.children)
                if (c >= 0 && size_t(c) < child.size()) child[c] = true;
        for (size_t i = 0; i < model.nodes.size(); ++i)
            if (!child[i]) roots.push_back(int(i));
    }

    std::vector<Primitive> prims;
    int64_t skipped = 0;
    size_t vertices = 0;  // of every primitive so far: a mesh instanced by many nodes is copied
    auto add_mesh = [&](int mesh_index, const Eigen::Matrix4d& world) {
        if (mesh_index < 0 || size_t(mesh_index) >= model.meshes.size())
            fail(file, "mesh {} does not exist ({} meshes)", mesh_index, model.meshes.size());
        const auto& gm = model.meshes[mesh_index];
        for (size_t p = 0; p < gm.primitives.size(); ++p) {
            const auto& prim = gm.primitives[p];
            const std::string where = fmt::format("{}: mesh {} primitive {}", file, mesh_index, p);
            // Strips and fans are read as lists, except Draco's (its decoder gives faces).
            const bool draco = prim.extensions.count("KHR_draco_mesh_compression") > 0;
            const bool strip_or_fan = prim.mode == TINYGLTF_MODE_TRIANGLE_STRIP ||
                                      prim.mode == TINYGLTF_MODE_TRIANGLE_FAN;
            if (prim.mode != -1 && prim.mode != TINYGLTF_MODE_TRIANGLES &&
                (!strip_or_fan || draco)) {
                spdlog::warn("{}: mode {} is not TRIANGLES{}, skipped", where, prim.mode,
                             draco ? "" : ", TRIANGLE_STRIP or TRIANGLE_FAN");
                ++skipped;
                continue;
            }
            prims.push_back(read_primitive(model, prim, world, file, where));
            apply_uv_transform(model, prim.material, prims.back().mesh, file);
            vertices += prims.back().mesh.vertex_count();
            if (vertices > size_t(kMaxVertices))
                fail(file, "the primitives hold more than the limit of {} vertices", kMaxVertices);
        }
    };
    // Depth first without recursion (a chain of nodes may be as deep as the file is long); a
    // node reached twice is an error (glTF nodes form disjoint trees), which also ends cycles
    // and a shared subtree's exponential revisits.
    std::vector<char> reached(model.nodes.size(), 0);
    std::vector<std::pair<int, Eigen::Matrix4d>> stack;
    auto push = [&](int node, const Eigen::Matrix4d& parent) {
        if (node < 0 || size_t(node) >= model.nodes.size())
            fail(file, "node {} does not exist ({} nodes)", node, model.nodes.size());
        if (reached[size_t(node)])
            fail(file, "node {} is reached twice (glTF nodes form trees without cycles)", node);
        reached[size_t(node)] = 1;
        stack.emplace_back(node, parent);
    };
    if (roots.empty())
        for (size_t m = 0; m < model.meshes.size(); ++m)
            add_mesh(int(m), Eigen::Matrix4d::Identity());
    for (auto r = roots.rbegin(); r != roots.rend(); ++r) push(*r, Eigen::Matrix4d::Identity());
    while (!stack.empty()) {
        const auto [node, parent] = stack.back();
        stack.pop_back();
        const auto& nd = model.nodes[size_t(node)];
        const Eigen::Matrix4d world = parent * node_local_transform(nd);
        if (nd.mesh >= 0) add_mesh(nd.mesh, world);
        for (auto c = nd.children.rbegin(); c != nd.children.rend(); ++c) push(*c, world);
    }
    if (prims.empty())
        fail(file, "no triangle primitives{}",
             skipped ? fmt::format(" ({} non-triangle primitives skipped)", skipped) : "");

    // Merge. An attribute present on some primitives only is generated for the others, so the
    // authored ones survive.
    bool any_n = false, any_uv = false, any_t = false, all_n = true, all_uv = true, all_t = true;
    for (const auto& p : prims) {
        any_n |= p.has_normals;
        all_n &= p.has_normals;
        any_uv |= p.has_uvs;
        all_uv &= p.has_uvs;
        any_t |= p.has_tangents;
        all_t &= p.has_tangents;
    }
    Asset asset;
    Mesh& mesh = asset.mesh;
    for (auto& p : prims) {
        if (any_n && !p.has_normals) generate_normals(p.mesh);
        if (any_uv && !p.has_uvs) generate_uvs(p.mesh);
        if (any_t && !p.has_tangents) {
            if (p.mesh.normals.empty()) generate_normals(p.mesh);
            if (p.mesh.uvs.empty()) generate_uvs(p.mesh);
            generate_tangents(p.mesh);
            if (!any_n) p.mesh.normals.clear();
            if (!any_uv) p.mesh.uvs.clear();
        }
        const int offset = int(mesh.positions.size());
        mesh.positions.insert(mesh.positions.end(), p.mesh.positions.begin(),
                              p.mesh.positions.end());
        mesh.normals.insert(mesh.normals.end(), p.mesh.normals.begin(), p.mesh.normals.end());
        mesh.uvs.insert(mesh.uvs.end(), p.mesh.uvs.begin(), p.mesh.uvs.end());
        mesh.tangents.insert(mesh.tangents.end(), p.mesh.tangents.begin(), p.mesh.tangents.end());
        for (const Vec3i& t : p.mesh.triangles)
            mesh.triangles.push_back(t + Vec3i::Constant(offset));
    }
    if ((any_n && !all_n) || (any_uv && !all_uv) || (any_t && !all_t))
        spdlog::warn("{}: some primitives lack normals, UVs or tangents; generated for those",
                     file);

    // One Mesh carries one Material: the first primitive's.
    std::set<int> materials;
    for (const auto& p : prims) materials.insert(p.material);
    if (materials.size() > 1)
        spdlog::warn("{}: primitives use {} materials; using material {} for the whole mesh", file,
                     materials.size(), prims.front().material);
    read_material(model, prims.front().material, path, asset);
    return asset;
}

}  // namespace detail

// ---- writing ----

namespace {

constexpr int kFloat = 5126, kUInt = 5125, kByte = 5120, kUShort = 5123;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

struct GltfBuilder {
    std::vector<uint8_t> bin;
    json views = json::array(), accessors = json::array();

    size_t append(const void* data, size_t size) {
        while (bin.size() % 4) bin.push_back(0);  // every view 4-byte aligned
        const size_t offset = bin.size();
        const auto* p = static_cast<const uint8_t*>(data);
        bin.insert(bin.end(), p, p + size);
        return offset;
    }
    int view(const void* data, size_t size, int target) {
        json v = {{"buffer", 0}, {"byteOffset", append(data, size)}, {"byteLength", size}};
        if (target) v["target"] = target;
        views.push_back(v);
        return int(views.size()) - 1;
    }
    template <int N>
    int float_accessor(const std::vector<Eigen::Matrix<float, N, 1>>& data, const char* type,
                       bool bounds) {
        std::vector<float> flat(data.size() * N);
        for (size_t i = 0; i < data.size(); ++i)
            for (int k = 0; k < N; ++k) flat[i * N + k] = data[i][k];
        json a = {{"bufferView", view(flat.data(), flat.size() * 4, kArrayBuffer)},
                  {"componentType", kFloat},
                  {"count", data.size()},
                  {"type", type}};
        if (bounds) {  // required for POSITION by the glTF spec
            Eigen::Matrix<float, N, 1> lo = data[0], hi = data[0];
            for (const auto& d : data) {
                lo = lo.cwiseMin(d);
                hi = hi.cwiseMax(d);
            }
            a["min"] = std::vector<float>(lo.data(), lo.data() + N);
            a["max"] = std::vector<float>(hi.data(), hi.data() + N);
        }
        accessors.push_back(a);
        return int(accessors.size()) - 1;
    }
    // An integer accessor (KHR_mesh_quantization) of `components` per element, stored padded
    // to `stored` (glTF aligns vertex attributes to 4 bytes); `values` already quantized.
    template <typename Int>
    int int_accessor(const std::vector<Int>& values, int stored, int components, int component_type,
                     bool normalized, const char* type, bool bounds) {
        const int v = view(values.data(), values.size() * sizeof(Int), kArrayBuffer);
        if (stored != components) views[size_t(v)]["byteStride"] = stored * int(sizeof(Int));
        json a = {{"bufferView", v},
                  {"componentType", component_type},
                  {"count", values.size() / size_t(stored)},
                  {"type", type}};
        if (normalized) a["normalized"] = true;
        if (bounds) {
            std::vector<int> lo(size_t(components), std::numeric_limits<int>::max()),
                hi(size_t(components), std::numeric_limits<int>::min());
            for (size_t i = 0; i < values.size(); ++i) {
                const size_t k = i % size_t(stored);
                if (k >= size_t(components)) continue;
                lo[k] = std::min(lo[k], int(values[i]));
                hi[k] = std::max(hi[k], int(values[i]));
            }
            a["min"] = lo;
            a["max"] = hi;
        }
        accessors.push_back(a);
        return int(accessors.size()) - 1;
    }
};

// POSITION, NORMAL, TEXCOORD_0, TANGENT as KHR_mesh_quantization stores them: positions as
// unsigned shorts over the bounds' largest side (the node's transform dequantizes them, in
// `node`), normals and tangents as normalized bytes, UVs in [0, 1] as normalized unsigned
// shorts (others stay float).
json quantized_attributes(GltfBuilder& b, const Mesh& mesh, json& node) {
    Eigen::AlignedBox3f box;
    for (const Vec3f& p : mesh.positions) box.extend(p);
    // One scale for all axes (as gltfpack): the node's transform also applies to the normals
    // (by its inverse transpose), and a non-uniform one would bend them.
    const Vec3f lo = box.min();
    const float size = std::max(box.sizes().maxCoeff(), 1e-30f);
    std::vector<uint16_t> pos;
    for (const Vec3f& p : mesh.positions)
        for (int k = 0; k < 4; ++k)  // padded to 8 bytes
            pos.push_back(k < 3 ? uint16_t(std::lround((p[k] - lo[k]) / size * 65535.0f)) : 0);
    json attributes = {{"POSITION", b.int_accessor(pos, 4, 3, kUShort, false, "VEC3", true)}};
    node["translation"] = {lo.x(), lo.y(), lo.z()};
    node["scale"] = {size / 65535.0f, size / 65535.0f, size / 65535.0f};
    auto snorm8 = [](float v) { return int8_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 127.0f)); };
    if (!mesh.normals.empty()) {
        std::vector<int8_t> q;
        for (const Vec3f& v : mesh.normals)
            for (int k = 0; k < 4; ++k) q.push_back(k < 3 ? snorm8(v[k]) : 0);  // 4-byte aligned
        attributes["NORMAL"] = b.int_accessor(q, 4, 3, kByte, true, "VEC3", false);
    }
    if (!mesh.tangents.empty()) {
        std::vector<int8_t> q;
        for (const Vec4f& v : mesh.tangents)
            for (int k = 0; k < 4; ++k) q.push_back(snorm8(v[k]));
        attributes["TANGENT"] = b.int_accessor(q, 4, 4, kByte, true, "VEC4", false);
    }
    if (!mesh.uvs.empty()) {
        const bool unit = std::all_of(mesh.uvs.begin(), mesh.uvs.end(), [](const Vec2f& uv) {
            return uv.minCoeff() >= 0.0f && uv.maxCoeff() <= 1.0f;
        });
        if (unit) {
            std::vector<uint16_t> q;
            for (const Vec2f& v : mesh.uvs)
                for (int k = 0; k < 2; ++k) q.push_back(uint16_t(std::lround(v[k] * 65535.0f)));
            attributes["TEXCOORD_0"] = b.int_accessor(q, 2, 2, kUShort, true, "VEC2", false);
        } else {
            attributes["TEXCOORD_0"] = b.float_accessor<2>(mesh.uvs, "VEC2", false);
        }
    }
    return attributes;
}

// The primitive as KHR_draco_mesh_compression stores it: one Draco bitstream in a buffer view
// and accessors without views (the decoder fills them). Returns the attribute accessors; the
// extension object goes to `extension`, the index accessor to `indices`.
json draco_attributes(GltfBuilder& b, const Mesh& mesh, json& extension, int& indices,
                      const std::string& file) {
    draco::Mesh dm;
    const size_t n = mesh.positions.size();
    dm.set_num_points(uint32_t(n));
    for (const Vec3i& t : mesh.triangles)
        dm.AddFace({draco::PointIndex(uint32_t(t[0])), draco::PointIndex(uint32_t(t[1])),
                    draco::PointIndex(uint32_t(t[2]))});
    json attributes = json::object(), ids = json::object();
    auto add = [&](const char* name, draco::GeometryAttribute::Type type, int components,
                   const float* data, size_t stride_floats, const char* gltf_type) {
        draco::GeometryAttribute ga;
        ga.Init(type, nullptr, uint8_t(components), draco::DT_FLOAT32, false,
                int64_t(sizeof(float)) * components, 0);
        const int id = dm.AddAttribute(ga, true, uint32_t(n));
        for (size_t i = 0; i < n; ++i)
            dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)),
                                                data + i * stride_floats);
        json a = {{"componentType", kFloat}, {"count", n}, {"type", gltf_type}};
        b.accessors.push_back(a);
        attributes[name] = int(b.accessors.size()) - 1;
        ids[name] = dm.attribute(id)->unique_id();
    };
    add("POSITION", draco::GeometryAttribute::POSITION, 3, mesh.positions[0].data(), 3, "VEC3");
    {  // POSITION bounds (required by the spec)
        Eigen::AlignedBox3f box;
        for (const Vec3f& p : mesh.positions) box.extend(p);
        json& a = b.accessors[size_t(attributes["POSITION"].get<int>())];
        a["min"] = {box.min().x(), box.min().y(), box.min().z()};
        a["max"] = {box.max().x(), box.max().y(), box.max().z()};
    }
    if (!mesh.normals.empty())
        add("NORMAL", draco::GeometryAttribute::NORMAL, 3, mesh.normals[0].data(), 3, "VEC3");
    if (!mesh.uvs.empty())
        add("TEXCOORD_0", draco::GeometryAttribute::TEX_COORD, 2, mesh.uvs[0].data(), 2, "VEC2");
    if (!mesh.tangents.empty())
        add("TANGENT", draco::GeometryAttribute::GENERIC, 4, mesh.tangents[0].data(), 4, "VEC4");
    draco::Encoder encoder;
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 12);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 14);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::GENERIC, 12);
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeMeshToBuffer(dm, &buffer);
    if (!status.ok()) fail(file, "Draco encoding failed: {}", status.error_msg_string());
    extension = {{"bufferView", b.view(buffer.data(), buffer.size(), 0)}, {"attributes", ids}};
    b.accessors.push_back(
        {{"componentType", kUInt}, {"count", mesh.triangles.size() * 3}, {"type", "SCALAR"}});
    indices = int(b.accessors.size()) - 1;
    return attributes;
}

}  // namespace

void write_gltf(const fs::path& path, const Asset& asset, const GltfWriteOptions& options) {
    const std::string file = path.string();
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".gltf" && ext != ".glb") fail(file, "expected a .gltf or .glb file name");
    const bool binary = ext == ".glb";
    const Mesh& mesh = asset.mesh;
    const size_t n = mesh.positions.size();
    if (n == 0 || mesh.triangles.empty()) fail(file, "nothing to write: the mesh has no triangles");
    for (const auto& [count, name] :
         {std::pair{mesh.normals.size(), "normals"}, std::pair{mesh.uvs.size(), "UVs"},
          std::pair{mesh.tangents.size(), "tangents"}})
        if (count != 0 && count != n) fail(file, "mesh has {} {} for {} vertices", count, name, n);
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k)
            if (mesh.triangles[t][k] < 0 || size_t(mesh.triangles[t][k]) >= n)
                fail(file, "triangle {}: index {} out of range ({} vertices)", t,
                     mesh.triangles[t][k], n);

    GltfBuilder b;
    json attributes, node = {{"mesh", 0}}, draco_extension;
    std::vector<std::string> required;
    int index_accessor = -1;
    if (options.draco) {
        attributes = draco_attributes(b, mesh, draco_extension, index_accessor, file);
        required.push_back("KHR_draco_mesh_compression");
    } else {
        if (options.quantize) {
            attributes = quantized_attributes(b, mesh, node);
            required.push_back("KHR_mesh_quantization");
        } else {
            attributes = {{"POSITION", b.float_accessor<3>(mesh.positions, "VEC3", true)}};
            if (!mesh.normals.empty())
                attributes["NORMAL"] = b.float_accessor<3>(mesh.normals, "VEC3", false);
            if (!mesh.uvs.empty())
                attributes["TEXCOORD_0"] = b.float_accessor<2>(mesh.uvs, "VEC2", false);
            if (!mesh.tangents.empty())
                attributes["TANGENT"] = b.float_accessor<4>(mesh.tangents, "VEC4", false);
        }
        std::vector<uint32_t> idx(mesh.triangles.size() * 3);
        for (size_t t = 0; t < mesh.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) idx[t * 3 + k] = uint32_t(mesh.triangles[t][k]);
        b.accessors.push_back(
            {{"bufferView", b.view(idx.data(), idx.size() * 4, kElementArrayBuffer)},
             {"componentType", kUInt},
             {"count", idx.size()},
             {"type", "SCALAR"}});
        index_accessor = int(b.accessors.size()) - 1;
    }

    // Textures: PNG, embedded in the GLB's buffer or written beside the .gltf.
    json images = json::array(), textures = json::array();
    std::vector<std::pair<fs::path, std::vector<uint8_t>>> side_files;
    const std::string stem = path.stem().string();
    auto add_texture = [&](const Image& image, bool srgb, const char* suffix) {
        std::vector<uint8_t> png =
            detail::encode_png(image, srgb, fmt::format("{}: {} texture", file, suffix));
        if (binary) {
            images.push_back(
                {{"bufferView", b.view(png.data(), png.size(), 0)}, {"mimeType", "image/png"}});
        } else {
            const std::string name = stem + "_" + suffix + ".png";
            images.push_back({{"uri", name}});
            side_files.emplace_back(path.parent_path() / name, std::move(png));
        }
        textures.push_back({{"sampler", 0}, {"source", images.size() - 1}});
        return int(textures.size()) - 1;
    };
    const Material& m = asset.material;
    json pbr = {{"baseColorFactor", json::array({m.albedo.x(), m.albedo.y(), m.albedo.z(), 1.0f})},
                {"metallicFactor", 0.0f},
                {"roughnessFactor", m.roughness}};
    json material = {{"name", "lsf_" + m.type}, {"extras", json{{"lsf", material_to_json(m)}}}};
    if (asset.albedo_map)
        pbr["baseColorTexture"] = {{"index", add_texture(*asset.albedo_map, true, "albedo")}};
    if (asset.metallic_roughness_map)
        pbr["metallicRoughnessTexture"] = {
            {"index", add_texture(*asset.metallic_roughness_map, false, "metallic_roughness")}};
    if (asset.normal_map)
        material["normalTexture"] = {{"index", add_texture(*asset.normal_map, false, "normal")}};
    material["pbrMetallicRoughness"] = pbr;

    json buffer = {{"byteLength", b.bin.size()}};
    if (!binary) buffer["uri"] = stem + ".bin";
    json primitive = {
        {"attributes", attributes}, {"indices", index_accessor}, {"material", 0}, {"mode", 4}};
    if (options.draco) primitive["extensions"] = {{"KHR_draco_mesh_compression", draco_extension}};
    json doc = json::object();
    doc["asset"] = {{"version", "2.0"}, {"generator", "lsf"}};
    if (!required.empty()) {
        doc["extensionsUsed"] = required;
        doc["extensionsRequired"] = required;
    }
    doc["scene"] = 0;
    doc["scenes"] = json::array({json{{"nodes", json::array({0})}}});
    doc["nodes"] = json::array({node});
    doc["meshes"] = json::array({json{{"primitives", json::array({primitive})}}});
    doc["materials"] = json::array({material});
    doc["accessors"] = b.accessors;
    doc["bufferViews"] = b.views;
    doc["buffers"] = json::array({buffer});
    if (!textures.empty()) {
        // Linear magnification, trilinear minification, repeat wrapping.
        doc["samplers"] = json::array(
            {json{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 10497}, {"wrapT", 10497}}});
        doc["textures"] = textures;
        doc["images"] = images;
    }
    std::string text = doc.dump(binary ? -1 : 1);

    if (!binary) {
        // Side files first, the .gltf last: a reader never sees a .gltf whose files are missing.
        atomic_write_bytes(path.parent_path() / (stem + ".bin"), b.bin.data(), b.bin.size());
        for (const auto& [p, png] : side_files) atomic_write_bytes(p, png.data(), png.size());
        atomic_write_text(path, text);
        return;
    }
    // GLB container: 12-byte header, JSON chunk (space-padded), BIN chunk (zero-padded).
    while (text.size() % 4) text.push_back(' ');
    std::vector<uint8_t> bin = std::move(b.bin);
    while (bin.size() % 4) bin.push_back(0);
    std::vector<uint8_t> glb;
    auto u32 = [&](uint32_t v) {
        const auto* p = reinterpret_cast<const uint8_t*>(&v);
        glb.insert(glb.end(), p, p + 4);
    };
    const uint32_t total = 12 + 8 + uint32_t(text.size()) + 8 + uint32_t(bin.size());
    u32(0x46546C67u);  // "glTF"
    u32(2);
    u32(total);
    u32(uint32_t(text.size()));
    u32(0x4E4F534Au);  // "JSON"
    glb.insert(glb.end(), text.begin(), text.end());
    u32(uint32_t(bin.size()));
    u32(0x004E4942u);  // "BIN\0"
    glb.insert(glb.end(), bin.begin(), bin.end());
    atomic_write_bytes(path, glb.data(), glb.size());
}

}  // namespace lsf
