// OFF / COFF reader (Geomview Object File Format, ASCII):
//   OFF | COFF            header keyword (counts may follow on the same line)
//   nv nf [ne]
//   x y z [r g b [a]]     nv vertex lines (COFF colours are ignored)
//   n i0 ... i(n-1) [rgb] nf face lines, 0-based indices, fan-triangulated
// '#' starts a comment. Every malformed or truncated element is an error naming file:line.
#include "core/asset.h"

#include "core/asset_internal.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/limits.h"

#include <algorithm>
#include <charconv>
#include <string_view>

namespace lsf::detail {
namespace fs = std::filesystem;

namespace {

// Splits the text into non-empty, comment-stripped lines of whitespace-separated tokens.
class Lines {
public:
    explicit Lines(const std::string& text) : text_(text) {}

    // Next non-empty line's tokens; false at end of file.
    bool next(std::vector<std::string_view>& tokens) {
        tokens.clear();
        while (pos_ < text_.size()) {
            size_t end = text_.find('\n', pos_);
            if (end == std::string::npos) end = text_.size();
            std::string_view line(text_.data() + pos_, end - pos_);
            pos_ = end + 1;
            ++line_;
            if (const size_t hash = line.find('#'); hash != std::string_view::npos)
                line = line.substr(0, hash);
            size_t i = 0;
            while (i < line.size()) {
                while (i < line.size() && std::isspace((unsigned char)line[i])) ++i;
                size_t j = i;
                while (j < line.size() && !std::isspace((unsigned char)line[j])) ++j;
                if (j > i) tokens.push_back(line.substr(i, j - i));
                i = j;
            }
            if (!tokens.empty()) return true;
        }
        return false;
    }
    int64_t line() const { return line_; }
    size_t offset() const { return std::min(pos_, text_.size()); }

private:
    const std::string& text_;
    size_t pos_ = 0;
    int64_t line_ = 0;
};

bool parse(std::string_view s, float& out) {
    // from_chars accepts "nan" and "inf", so a NaN vertex reaches finalize_mesh's named error.
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}
bool parse(std::string_view s, int64_t& out) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

Asset load_off(const fs::path& path) {
    const std::string file = path.string();
    const std::string text = read_file_text(path);
    Lines lines(text);
    std::vector<std::string_view> tok;
    auto at = [&] { return fmt::format("{}:{}", file, lines.line()); };

    if (!lines.next(tok)) fail(file, "empty file, expected an OFF header");
    const std::string_view keyword = tok[0];
    if (keyword != "OFF" && keyword != "COFF") {
        if (keyword.find("OFF") != std::string_view::npos)
            fail(at(), "'{}' variant is not supported (expected OFF or COFF)", keyword);
        fail(at(), "expected the header 'OFF' or 'COFF', got '{}'", keyword);
    }
    if (tok.size() > 1 && tok[1] == "BINARY") fail(at(), "binary OFF is not supported");
    std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
    if (counts.empty()) {
        if (!lines.next(tok)) fail(file, "unexpected end of file: expected 'vertices faces edges'");
        counts = tok;
    }
    int64_t nv = -1, nf = -1;
    if (counts.size() < 2 || !parse(counts[0], nv) || !parse(counts[1], nf) || nv < 0 || nf < 0)
        fail(at(), "expected non-negative vertex and face counts");
    if (nv > kMaxVertices || nf > kMaxTriangles)
        fail(at(), "counts {} / {} exceed the limits of {} vertices and {} faces", nv, nf,
             kMaxVertices, kMaxTriangles);
    // What is reserved is what the bytes left can hold (a vertex line has at least "0 0 0\n", a
    // face line "3 0 1 2\n"): the counts are the file's, and a 20-byte file claiming 2^25
    // vertices must not reserve 400 MB. A count beyond the lines is the error below, naming
    // the line.
    const size_t left = text.size() - lines.offset();

    Asset asset;
    Mesh& mesh = asset.mesh;
    mesh.positions.reserve(std::min(size_t(nv), left / 6 + 1));
    for (int64_t i = 0; i < nv; ++i) {
        if (!lines.next(tok))
            fail(fmt::format("{}:{}", file, lines.line()),
                 "unexpected end of file: expected {} vertices, found {}", nv, i);
        Vec3f p;
        if (tok.size() < 3)
            fail(at(), "vertex {}: expected 3 coordinates, found {}", i, tok.size());
        for (int k = 0; k < 3; ++k)
            if (!parse(tok[k], p[k])) fail(at(), "vertex {}: '{}' is not a number", i, tok[k]);
        mesh.positions.push_back(p);
    }
    mesh.triangles.reserve(std::min(size_t(nf), left / 8 + 1));
    for (int64_t f = 0; f < nf; ++f) {
        if (!lines.next(tok))
            fail(fmt::format("{}:{}", file, lines.line()),
                 "unexpected end of file: expected {} faces, found {}", nf, f);
        int64_t n = 0;
        if (!parse(tok[0], n) || n < 3)
            fail(at(), "face {}: expected a corner count >= 3, got '{}'", f, tok[0]);
        if (int64_t(tok.size()) - 1 < n)
            fail(at(), "face {}: expected {} indices, found {}", f, n, tok.size() - 1);
        std::vector<int> corner(static_cast<size_t>(n));
        for (int64_t c = 0; c < n; ++c) {
            int64_t idx = 0;
            if (!parse(tok[1 + c], idx)) fail(at(), "face {}: '{}' is not an index", f, tok[1 + c]);
            if (idx < 0 || idx >= nv)
                fail(at(), "face {}: index {} out of range ({} vertices)", f, idx, nv);
            corner[c] = int(idx);
        }
        for (int64_t c = 1; c + 1 < n; ++c)
            mesh.triangles.emplace_back(corner[0], corner[c], corner[c + 1]);
    }
    return asset;
}

}  // namespace lsf::detail
