// mesh_io.cpp — OBJ / PLY / STL writers, OBJ / PLY / STL / OFF readers; see mesh_io.h.
#include "vdb_particle_iso/mesh_io.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <iterator>
#include <limits>
#include <ostream>
#include <sstream>
#include <string_view>
#include <unordered_map>

namespace vpi {

namespace {

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;

const char* const kKnownExtensions = ".obj, .ply, .stl";

std::string lowerExtension(const std::string& path)
{
    const auto slash = path.find_last_of('/');
    const auto dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
    std::string ext = path.substr(dot);
    for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

void validateForWriting(const TriangleMesh& mesh)
{
    if (!mesh.normals.empty() && mesh.normals.size() != mesh.vertices.size()) {
        throw Error(Error::Kind::Internal, "mesh has " + std::to_string(mesh.normals.size())
            + " normals for " + std::to_string(mesh.vertices.size()) + " vertices");
    }
    if (mesh.vertices.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())
        || mesh.triangles.size() > std::numeric_limits<std::uint32_t>::max()) {
        throw Error(Error::Kind::Internal, "mesh too large for OBJ/PLY/STL output");
    }
    const std::size_t n = mesh.vertices.size();
    std::vector<std::string> names{"x", "y", "z", "nx", "ny", "nz"};
    for (const VertexAttribute& a : mesh.attributes) {
        if (!a.fits(n)) {
            throw Error(Error::Kind::Internal, "vertex attribute '" + a.name + "' has " +
                std::to_string(a.values.size()) + " values for " + std::to_string(n) +
                " vertices of " + std::to_string(a.components) + " components");
        }
        if (!isAttributeName(a.name)) {
            throw Error(Error::Kind::InvalidSetting, "vertex attribute name '" + a.name +
                "' is not a PLY property name (letters, digits and _)");
        }
        const std::vector<std::string> own = a.components == 1
            ? std::vector<std::string>{a.name}
            : std::vector<std::string>{a.name + "x", a.name + "y", a.name + "z"};
        for (const std::string& p : own) {
            if (std::find(names.begin(), names.end(), p) != names.end()) {
                throw Error(Error::Kind::InvalidSetting, "vertex attribute '" + a.name +
                    "' gives the PLY property '" + p + "' twice");
            }
            names.push_back(p);
        }
    }
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
        for (auto v : mesh.triangles[f]) {
            if (v >= n) {
                throw Error(Error::Kind::Internal, "mesh triangle " + std::to_string(f)
                    + " has vertex index " + std::to_string(v) + " >= " + std::to_string(n));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Buffered output: text/binary appended to a string, written in large blocks.
class Out
{
public:
    explicit Out(std::ostream& os) : mOs(os) { mBuf.reserve(kBlock + 256); }
    ~Out() = default;

    void text(const char* s) { mBuf.append(s); maybeFlush(); }
    void ch(char c) { mBuf.push_back(c); }
    void num(double v)
    {
        char tmp[64];
        const auto r = std::to_chars(tmp, tmp + sizeof(tmp), v, std::chars_format::general, 9);
        mBuf.append(tmp, r.ptr);
    }
    void num(std::uint64_t v)
    {
        char tmp[32];
        const auto r = std::to_chars(tmp, tmp + sizeof(tmp), v);
        mBuf.append(tmp, r.ptr);
    }
    void u8(std::uint8_t v) { mBuf.push_back(static_cast<char>(v)); }
    void u16(std::uint16_t v)
    {
        mBuf.push_back(static_cast<char>(v & 0xff));
        mBuf.push_back(static_cast<char>((v >> 8) & 0xff));
    }
    void u32(std::uint32_t v)
    {
        for (int i = 0; i < 4; ++i) mBuf.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    }
    void f32(double v)
    {
        const float f = static_cast<float>(v);
        std::uint32_t bits;
        std::memcpy(&bits, &f, 4);
        u32(bits);
    }
    void raw(const char* p, std::size_t n) { mBuf.append(p, n); }
    void maybeFlush()
    {
        if (mBuf.size() >= kBlock) flush();
    }
    void flush()
    {
        mOs.write(mBuf.data(), static_cast<std::streamsize>(mBuf.size()));
        mBuf.clear();
    }

private:
    static constexpr std::size_t kBlock = 1 << 20;
    std::ostream& mOs;
    std::string mBuf;
};

void writeObj(std::ostream& os, const TriangleMesh& mesh)
{
    Out out(os);
    out.text("# vdb_particle_iso\n");
    for (const auto& v : mesh.vertices) {
        out.text("v ");
        out.num(v[0]); out.ch(' '); out.num(v[1]); out.ch(' '); out.num(v[2]); out.ch('\n');
        out.maybeFlush();
    }
    for (const auto& n : mesh.normals) {
        out.text("vn ");
        out.num(n[0]); out.ch(' '); out.num(n[1]); out.ch(' '); out.num(n[2]); out.ch('\n');
        out.maybeFlush();
    }
    const bool withNormals = !mesh.normals.empty();
    for (const auto& t : mesh.triangles) {
        out.ch('f');
        for (auto idx : t) {
            const std::uint64_t i = std::uint64_t(idx) + 1;
            out.ch(' ');
            out.num(i);
            if (withNormals) { out.ch('/'); out.ch('/'); out.num(i); }
        }
        out.ch('\n');
        out.maybeFlush();
    }
    out.flush();
}

void writePly(std::ostream& os, const TriangleMesh& mesh)
{
    Out out(os);
    const bool withNormals = !mesh.normals.empty();
    std::string header = "ply\nformat binary_little_endian 1.0\ncomment vdb_particle_iso\n";
    header += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
    header += "property float x\nproperty float y\nproperty float z\n";
    if (withNormals) header += "property float nx\nproperty float ny\nproperty float nz\n";
    for (const VertexAttribute& a : mesh.attributes) {
        if (a.components == 1) {
            header += "property float " + a.name + "\n";
        } else {
            for (const char* axis : {"x", "y", "z"}) header += "property float " + a.name + axis + "\n";
        }
    }
    header += "element face " + std::to_string(mesh.triangles.size()) + "\n";
    header += "property list uchar int vertex_indices\nend_header\n";
    out.raw(header.data(), header.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        const auto& v = mesh.vertices[i];
        out.f32(v[0]); out.f32(v[1]); out.f32(v[2]);
        if (withNormals) {
            const auto& n = mesh.normals[i];
            out.f32(n[0]); out.f32(n[1]); out.f32(n[2]);
        }
        for (const VertexAttribute& a : mesh.attributes)
            for (int c = 0; c < a.components; ++c) out.f32(a.values[i * std::size_t(a.components) + std::size_t(c)]);
        out.maybeFlush();
    }
    for (const auto& t : mesh.triangles) {
        out.u8(3);
        out.u32(t[0]); out.u32(t[1]); out.u32(t[2]);
        out.maybeFlush();
    }
    out.flush();
}

void writeStl(std::ostream& os, const TriangleMesh& mesh)
{
    Out out(os);
    char header[80];
    std::memset(header, ' ', sizeof(header));
    const char* title = "vdb_particle_iso binary STL";
    std::memcpy(header, title, std::strlen(title));
    out.raw(header, sizeof(header));
    out.u32(static_cast<std::uint32_t>(mesh.triangles.size()));
    for (const auto& t : mesh.triangles) {
        const Vec3d& a = mesh.vertices[t[0]];
        const Vec3d& b = mesh.vertices[t[1]];
        const Vec3d& c = mesh.vertices[t[2]];
        Vec3d n = (b - a).cross(c - a);
        const double len = n.length();
        n = (len > 0.0 && std::isfinite(len)) ? n / len : Vec3d(0.0);
        out.f32(n[0]); out.f32(n[1]); out.f32(n[2]);
        for (const Vec3d* p : {&a, &b, &c}) {
            out.f32((*p)[0]); out.f32((*p)[1]); out.f32((*p)[2]);
        }
        out.u16(0);
        out.maybeFlush();
    }
    out.flush();
}

// ---------------------------------------------------------------------------------------------
// Reading

[[noreturn]] void inputError(const std::string& path, const std::string& where,
    const std::string& what)
{
    throw Error(Error::Kind::InvalidInput, "cannot read mesh '" + path + "'"
        + (where.empty() ? std::string() : " (" + where + ")") + ": " + what);
}

std::string loadFile(const std::string& path)
{
    errno = 0;
    std::ifstream is(path, std::ios::in | std::ios::binary);
    if (!is) inputError(path, "", errno ? std::strerror(errno) : "cannot open");
    std::string data;
    is.seekg(0, std::ios::end);
    const auto size = is.tellg();
    if (size < 0) inputError(path, "", "cannot determine the file size");
    data.resize(static_cast<std::size_t>(size));
    is.seekg(0, std::ios::beg);
    if (size > 0 && !is.read(&data[0], size)) inputError(path, "", "read failed");
    return data;
}

std::size_t lineOf(const std::string& data, std::size_t pos)
{
    pos = std::min(pos, data.size());
    return 1 + static_cast<std::size_t>(std::count(data.begin(), data.begin() + long(pos), '\n'));
}

std::string lineWhere(std::size_t line) { return "line " + std::to_string(line); }
std::string offsetWhere(std::size_t off) { return "byte offset " + std::to_string(off); }

inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
inline bool isSpace(char c) { return isBlank(c) || c == '\n'; }

/// Parse a double at [p, end) (a leading '+' allowed). Returns false when there is none.
bool parseDouble(const char*& p, const char* end, double& value)
{
    const char* q = p;
    if (q < end && *q == '+') ++q;
    const auto r = std::from_chars(q, end, value, std::chars_format::general);
    if (r.ec != std::errc() || r.ptr == q) return false;
    p = r.ptr;
    return true;
}

bool parseInt(const char*& p, const char* end, long long& value)
{
    const char* q = p;
    if (q < end && *q == '+') ++q;
    const auto r = std::from_chars(q, end, value);
    if (r.ec != std::errc() || r.ptr == q) return false;
    p = r.ptr;
    return true;
}

/// Split the next line off [p, end): [b, eol) without its '\n'; @a p moves past it.
/// False when nothing is left.
bool nextLine(const char*& p, const char* end, const char*& b, const char*& eol)
{
    if (p >= end) return false;
    b = p;
    eol = static_cast<const char*>(std::memchr(p, '\n', std::size_t(end - p)));
    if (!eol) eol = end;
    p = eol < end ? eol + 1 : end;
    return true;
}

/// Fan-triangulate a polygon of corner vertex ids into @a tris.
void fan(const std::vector<std::uint32_t>& poly, std::vector<Tri>& tris)
{
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) tris.push_back({poly[0], poly[i], poly[i + 1]});
}

// --- OBJ

TriangleMesh readObj(const std::string& path, const std::string& data)
{
    TriangleMesh mesh;
    std::vector<Vec3d> vn;
    std::vector<std::int64_t> normalOf;   // per vertex: vn index from its first face corner, or -1
    std::vector<std::uint32_t> poly, polyN;
    bool anyCornerNormal = false;
    std::uint64_t maxV = 0, maxN = 0;     // largest 1-based references, checked at the end
    std::size_t maxVLine = 0, maxNLine = 0;

    const char* p = data.data();
    const char* const end = p + data.size();
    std::size_t line = 0;
    const char* q;
    const char* eol;
    while (nextLine(p, end, q, eol)) {
        ++line;
        while (q < eol && isBlank(*q)) ++q;
        if (q == eol || *q == '#') continue;
        const char* kw = q;
        while (q < eol && !isBlank(*q)) ++q;
        const std::size_t kwLen = std::size_t(q - kw);
        auto bad = [&](const std::string& what) { inputError(path, lineWhere(line), what); };
        auto skip = [&]() { while (q < eol && isBlank(*q)) ++q; };

        if ((kwLen == 1 && kw[0] == 'v') || (kwLen == 2 && kw[0] == 'v' && kw[1] == 'n')) {
            Vec3d x;
            for (int i = 0; i < 3; ++i) {
                skip();
                if (!parseDouble(q, eol, x[i]) || !std::isfinite(x[i])) {
                    bad(std::string("expected three finite numbers after '") + (kwLen == 1 ? "v" : "vn") + "'");
                }
            }
            if (kwLen == 1) mesh.vertices.push_back(x); else vn.push_back(x);
        } else if (kwLen == 1 && kw[0] == 'f') {
            poly.clear();
            polyN.clear();
            bool cornerNormals = true;
            for (;;) {
                skip();
                if (q == eol) break;
                long long a = 0, c = 0;
                bool hasC = false;
                if (!parseInt(q, eol, a)) bad("bad face corner");
                if (q < eol && *q == '/') {
                    ++q;
                    if (q < eol && *q == '/') {
                        ++q;
                        if (!parseInt(q, eol, c)) bad("bad normal index in face corner");
                        hasC = true;
                    } else {
                        long long b = 0;
                        if (q < eol && !isBlank(*q) && !parseInt(q, eol, b)) bad("bad texture index in face corner");
                        if (q < eol && *q == '/') {
                            ++q;
                            if (!parseInt(q, eol, c)) bad("bad normal index in face corner");
                            hasC = true;
                        }
                    }
                }
                if (q < eol && !isBlank(*q)) bad("bad face corner");
                // resolve vertex index
                std::int64_t vi;
                if (a > 0) {
                    vi = a - 1;
                    if (std::uint64_t(a) > maxV) { maxV = std::uint64_t(a); maxVLine = line; }
                } else if (a < 0) {
                    vi = std::int64_t(mesh.vertices.size()) + a;
                    if (vi < 0) bad("relative vertex index " + std::to_string(a) + " before the first vertex");
                } else {
                    bad("vertex index 0 (OBJ indices start at 1)");
                }
                if (vi > std::int64_t(std::numeric_limits<std::uint32_t>::max())) bad("vertex index too large");
                poly.push_back(static_cast<std::uint32_t>(vi));
                if (hasC) {
                    std::int64_t ni;
                    if (c > 0) {
                        ni = c - 1;
                        if (std::uint64_t(c) > maxN) { maxN = std::uint64_t(c); maxNLine = line; }
                    } else if (c < 0) {
                        ni = std::int64_t(vn.size()) + c;
                        if (ni < 0) bad("relative normal index " + std::to_string(c) + " before the first normal");
                    } else {
                        bad("normal index 0 (OBJ indices start at 1)");
                    }
                    if (ni > std::int64_t(std::numeric_limits<std::uint32_t>::max())) bad("normal index too large");
                    polyN.push_back(static_cast<std::uint32_t>(ni));
                } else {
                    cornerNormals = false;
                }
            }
            if (poly.size() < 3) bad("face with fewer than 3 corners");
            fan(poly, mesh.triangles);
            if (cornerNormals) {
                anyCornerNormal = true;
                for (std::size_t i = 0; i < poly.size(); ++i) {
                    if (normalOf.size() <= poly[i]) normalOf.resize(std::size_t(poly[i]) + 1, -1);
                    if (normalOf[poly[i]] < 0) normalOf[poly[i]] = polyN[i];
                }
            }
        }
        // everything else (vt, o, g, s, usemtl, mtllib, l, p, ...) is ignored
    }
    if (maxV > mesh.vertices.size()) {
        inputError(path, lineWhere(maxVLine), "vertex index " + std::to_string(maxV)
            + " out of range (" + std::to_string(mesh.vertices.size()) + " vertices)");
    }
    if (maxN > vn.size()) {
        inputError(path, lineWhere(maxNLine), "normal index " + std::to_string(maxN)
            + " out of range (" + std::to_string(vn.size()) + " normals)");
    }
    bool complete = anyCornerNormal && normalOf.size() >= mesh.vertices.size();
    if (complete) {
        for (std::size_t i = 0; i < mesh.vertices.size() && complete; ++i) complete = normalOf[i] >= 0;
    }
    if (complete) {
        mesh.normals.resize(mesh.vertices.size());
        for (std::size_t i = 0; i < mesh.vertices.size(); ++i) mesh.normals[i] = vn[std::size_t(normalOf[i])];
    } else if (!vn.empty() && vn.size() == mesh.vertices.size()) {
        mesh.normals = std::move(vn);
    }
    return mesh;
}

// --- PLY

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool plyTypeFromName(const std::string& s, PlyType& t)
{
    static const std::pair<const char*, PlyType> table[] = {
        {"char", PlyType::Int8}, {"int8", PlyType::Int8}, {"uchar", PlyType::UInt8},
        {"uint8", PlyType::UInt8}, {"short", PlyType::Int16}, {"int16", PlyType::Int16},
        {"ushort", PlyType::UInt16}, {"uint16", PlyType::UInt16}, {"int", PlyType::Int32},
        {"int32", PlyType::Int32}, {"uint", PlyType::UInt32}, {"uint32", PlyType::UInt32},
        {"float", PlyType::Float32}, {"float32", PlyType::Float32},
        {"double", PlyType::Float64}, {"float64", PlyType::Float64}};
    for (const auto& e : table) {
        if (s == e.first) { t = e.second; return true; }
    }
    return false;
}

std::size_t plySize(PlyType t)
{
    switch (t) {
    case PlyType::Int8: case PlyType::UInt8: return 1;
    case PlyType::Int16: case PlyType::UInt16: return 2;
    case PlyType::Int32: case PlyType::UInt32: case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
    }
    return 0;
}

bool plyIsInteger(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

struct PlyProperty
{
    std::string name;
    bool isList = false;
    PlyType countType = PlyType::UInt8;
    PlyType type = PlyType::Float32;
};

struct PlyElement
{
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> props;
};

enum class PlyFormat { Ascii, BinaryLE, BinaryBE };

class PlyData
{
public:
    PlyData(const std::string& path, const std::string& data, std::size_t pos, PlyFormat fmt)
        : mPath(path), mData(data), mPos(pos), mFmt(fmt) {}

    double read(PlyType t)
    {
        if (mFmt == PlyFormat::Ascii) return readAscii(t);
        const std::size_t n = plySize(t);
        if (mPos + n > mData.size()) {
            inputError(mPath, offsetWhere(mPos), "file truncated (PLY body shorter than its header says)");
        }
        unsigned char b[8];
        std::memcpy(b, mData.data() + mPos, n);
        mPos += n;
        if (mFmt == PlyFormat::BinaryBE) std::reverse(b, b + n);
        switch (t) {
        case PlyType::Int8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
        case PlyType::UInt8: return b[0];
        case PlyType::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
        case PlyType::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
        case PlyType::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
        case PlyType::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
        case PlyType::Float32: { float v; std::memcpy(&v, b, 4); return v; }
        case PlyType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
        }
        return 0.0;
    }

    [[noreturn]] void fail(const std::string& what) const
    {
        inputError(mPath, mFmt == PlyFormat::Ascii ? lineWhere(lineOf(mData, mPos)) : offsetWhere(mPos), what);
    }

    /// Position of the value just read (for error messages about its contents).
    std::size_t pos() const { return mPos; }

private:
    double readAscii(PlyType t)
    {
        const char* p = mData.data() + mPos;
        const char* end = mData.data() + mData.size();
        while (p < end && isSpace(*p)) ++p;
        if (p == end) {
            // report the line of the last value, not the empty line after it
            const char* last = p;
            while (last > mData.data() && isSpace(last[-1])) --last;
            mPos = std::size_t(last - mData.data());
            fail("unexpected end of file (PLY body shorter than its header says)");
        }
        mPos = std::size_t(p - mData.data());
        double v = 0.0;
        const char* q = p;
        if (!parseDouble(q, end, v) || (q < end && !isSpace(*q))) fail("bad number");
        if (plyIsInteger(t) && v != std::floor(v)) fail("expected an integer");
        mPos = std::size_t(q - mData.data());
        return v;
    }

    const std::string& mPath;
    const std::string& mData;
    std::size_t mPos;
    PlyFormat mFmt;
};

TriangleMesh readPly(const std::string& path, const std::string& data)
{
    // --- header
    std::vector<PlyElement> elements;
    PlyFormat fmt = PlyFormat::Ascii;
    bool haveFormat = false;
    std::size_t pos = 0, line = 0, bodyStart = std::string::npos;
    while (pos < data.size()) {
        ++line;
        std::size_t eol = data.find('\n', pos);
        if (eol == std::string::npos) eol = data.size();
        std::string text = data.substr(pos, eol - pos);
        pos = eol + 1;
        while (!text.empty() && isBlank(text.back())) text.pop_back();
        std::istringstream ls(text);
        std::string kw;
        ls >> kw;
        auto bad = [&](const std::string& what) { inputError(path, lineWhere(line), what); };
        if (line == 1) {
            if (kw != "ply") bad("not a PLY file (first line is not 'ply')");
            continue;
        }
        if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
        if (kw == "format") {
            std::string f, version;
            ls >> f >> version;
            if (f == "ascii") fmt = PlyFormat::Ascii;
            else if (f == "binary_little_endian") fmt = PlyFormat::BinaryLE;
            else if (f == "binary_big_endian") fmt = PlyFormat::BinaryBE;
            else bad("unknown PLY format '" + f + "'");
            haveFormat = true;
        } else if (kw == "element") {
            PlyElement e;
            long long count = -1;
            ls >> e.name >> count;
            if (!ls || count < 0) bad("bad element line");
            e.count = std::uint64_t(count);
            elements.push_back(e);
        } else if (kw == "property") {
            if (elements.empty()) bad("property before any element");
            PlyProperty prop;
            std::string t;
            ls >> t;
            if (t == "list") {
                std::string ct, it;
                ls >> ct >> it >> prop.name;
                prop.isList = true;
                if (!plyTypeFromName(ct, prop.countType) || !plyTypeFromName(it, prop.type)) bad("unknown list type");
                if (!plyIsInteger(prop.countType)) bad("list count type must be an integer type");
            } else {
                ls >> prop.name;
                if (!plyTypeFromName(t, prop.type)) bad("unknown property type '" + t + "'");
            }
            if (prop.name.empty()) bad("property without a name");
            elements.back().props.push_back(prop);
        } else if (kw == "end_header") {
            bodyStart = pos;
            break;
        } else {
            bad("unknown header keyword '" + kw + "'");
        }
    }
    if (bodyStart == std::string::npos) inputError(path, lineWhere(std::max<std::size_t>(line, 1)), "PLY header without end_header");
    if (!haveFormat) inputError(path, "", "PLY header without a format line");

    // --- body
    TriangleMesh mesh;
    PlyData in(path, data, std::min(bodyStart, data.size()), fmt);
    std::vector<std::uint32_t> poly;
    bool haveVertex = false;
    for (const PlyElement& e : elements) {
        if (e.name == "vertex" && !haveVertex) {
            haveVertex = true;
            int ix[6] = {-1, -1, -1, -1, -1, -1};
            static const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
            for (std::size_t i = 0; i < e.props.size(); ++i) {
                for (int k = 0; k < 6; ++k) {
                    if (e.props[i].name == names[k] && !e.props[i].isList) ix[k] = int(i);
                }
            }
            if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0) {
                inputError(path, "header", "vertex element without x, y, z properties");
            }
            const bool withNormals = ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
            if (e.count > data.size()) {   // every vertex needs at least one byte
                inputError(path, "header", "claims " + std::to_string(e.count) + " vertices, but the file has "
                    + std::to_string(data.size()) + " bytes");
            }
            mesh.vertices.resize(e.count);
            if (withNormals) mesh.normals.resize(e.count);
            std::vector<double> vals(e.props.size());
            for (std::uint64_t v = 0; v < e.count; ++v) {
                for (std::size_t i = 0; i < e.props.size(); ++i) {
                    const PlyProperty& prop = e.props[i];
                    if (prop.isList) {
                        const double n = in.read(prop.countType);
                        if (n < 0) in.fail("negative list length");
                        for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) in.read(prop.type);
                    } else {
                        vals[i] = in.read(prop.type);
                    }
                }
                for (int k = 0; k < 3; ++k) {
                    mesh.vertices[v][k] = vals[std::size_t(ix[k])];
                    if (!std::isfinite(mesh.vertices[v][k])) in.fail("vertex " + std::to_string(v) + " is not finite");
                    if (withNormals) mesh.normals[v][k] = vals[std::size_t(ix[k + 3])];
                }
            }
        } else if (e.name == "face") {
            int listIx = -1;
            for (std::size_t i = 0; i < e.props.size(); ++i) {
                if (e.props[i].isList && (e.props[i].name == "vertex_indices" || e.props[i].name == "vertex_index")) {
                    listIx = int(i);
                }
            }
            if (listIx < 0) inputError(path, "header", "face element without a vertex_indices list");
            if (!plyIsInteger(e.props[std::size_t(listIx)].type)) {
                inputError(path, "header", "vertex_indices must have an integer type");
            }
            for (std::uint64_t f = 0; f < e.count; ++f) {
                for (std::size_t i = 0; i < e.props.size(); ++i) {
                    const PlyProperty& prop = e.props[i];
                    if (!prop.isList) { in.read(prop.type); continue; }
                    const double n = in.read(prop.countType);
                    if (n < 0) in.fail("negative list length");
                    if (int(i) != listIx) {
                        for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) in.read(prop.type);
                        continue;
                    }
                    if (n < 3) in.fail("face " + std::to_string(f) + " has fewer than 3 vertices");
                    poly.clear();
                    for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) {
                        const double idx = in.read(prop.type);
                        if (idx < 0 || idx > double(std::numeric_limits<std::uint32_t>::max())) {
                            in.fail("face " + std::to_string(f) + " has a bad vertex index");
                        }
                        poly.push_back(static_cast<std::uint32_t>(idx));
                    }
                    fan(poly, mesh.triangles);
                }
            }
        } else {
            for (std::uint64_t r = 0; r < e.count; ++r) {
                for (const PlyProperty& prop : e.props) {
                    if (prop.isList) {
                        const double n = in.read(prop.countType);
                        if (n < 0) in.fail("negative list length");
                        for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) in.read(prop.type);
                    } else {
                        in.read(prop.type);
                    }
                }
            }
        }
    }
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
        for (auto v : mesh.triangles[f]) {
            if (v >= mesh.vertices.size()) {
                inputError(path, "face data", "triangle " + std::to_string(f) + " uses vertex "
                    + std::to_string(v) + " of " + std::to_string(mesh.vertices.size()));
            }
        }
    }
    return mesh;
}

// --- STL

struct PosKey
{
    double x, y, z;
    bool operator==(const PosKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct PosHash
{
    std::size_t operator()(const PosKey& k) const
    {
        std::uint64_t h = 1469598103934665603ull;
        for (double d : {k.x, k.y, k.z}) {
            d += 0.0;   // -0 -> +0, so equal values hash equally
            std::uint64_t bits;
            std::memcpy(&bits, &d, 8);
            h = (h ^ bits) * 1099511628211ull;
            h ^= h >> 29;
        }
        return std::size_t(h);
    }
};

class VertexMerger
{
public:
    explicit VertexMerger(TriangleMesh& mesh) : mMesh(mesh) {}
    std::uint32_t id(const Vec3d& p)
    {
        const PosKey key{p[0], p[1], p[2]};
        const auto it = mMap.find(key);
        if (it != mMap.end()) return it->second;
        const auto id = static_cast<std::uint32_t>(mMesh.vertices.size());
        mMap.emplace(key, id);
        mMesh.vertices.push_back(p);
        return id;
    }
    void reserve(std::size_t n) { mMap.reserve(n); mMesh.vertices.reserve(n); }

private:
    TriangleMesh& mMesh;
    std::unordered_map<PosKey, std::uint32_t, PosHash> mMap;
};

TriangleMesh readStlBinary(const std::string& path, const std::string& data, std::uint32_t n)
{
    TriangleMesh mesh;
    VertexMerger merge(mesh);
    merge.reserve(std::size_t(n) / 2 + 16);
    mesh.triangles.reserve(n);
    auto f32 = [&](std::size_t off) {
        std::uint32_t bits = 0;
        for (int i = 0; i < 4; ++i) bits |= std::uint32_t(static_cast<unsigned char>(data[off + std::size_t(i)])) << (8 * i);
        float f;
        std::memcpy(&f, &bits, 4);
        return double(f);
    };
    for (std::uint32_t f = 0; f < n; ++f) {
        const std::size_t base = 84 + std::size_t(f) * 50;
        Tri t;
        for (int c = 0; c < 3; ++c) {
            const std::size_t off = base + 12 + std::size_t(c) * 12;
            const Vec3d p(f32(off), f32(off + 4), f32(off + 8));
            if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
                inputError(path, offsetWhere(off), "facet " + std::to_string(f) + " has a non-finite corner");
            }
            t[std::size_t(c)] = merge.id(p);
        }
        mesh.triangles.push_back(t);
    }
    return mesh;
}

/// Whitespace tokenizer with line numbers (ASCII STL).
class Tokens
{
public:
    explicit Tokens(const std::string& data) : mP(data.data()), mEnd(data.data() + data.size()) {}
    bool next(std::string_view& tok)
    {
        while (mP < mEnd && isSpace(*mP)) { if (*mP == '\n') ++mLine; ++mP; }
        if (mP == mEnd) return false;
        const char* b = mP;
        while (mP < mEnd && !isSpace(*mP)) ++mP;
        tok = std::string_view(b, std::size_t(mP - b));
        mTokLine = mLine;
        return true;
    }
    void skipLine()
    {
        while (mP < mEnd && *mP != '\n') ++mP;
    }
    std::size_t line() const { return mTokLine; }

private:
    const char* mP;
    const char* mEnd;
    std::size_t mLine = 1, mTokLine = 1;
};

TriangleMesh readStlAscii(const std::string& path, const std::string& data)
{
    TriangleMesh mesh;
    VertexMerger merge(mesh);
    Tokens tok(data);
    std::string_view t;
    auto bad = [&](const std::string& what) { inputError(path, lineWhere(tok.line()), what); };
    auto expect = [&](const char* word) {
        if (!tok.next(t)) bad(std::string("unexpected end of file, expected '") + word + "'");
        if (t != word) bad(std::string("expected '") + word + "', found '" + std::string(t) + "'");
    };
    auto number = [&]() {
        if (!tok.next(t)) bad("unexpected end of file, expected a number");
        const char* p = t.data();
        double v = 0.0;
        if (!parseDouble(p, t.data() + t.size(), v) || p != t.data() + t.size() || !std::isfinite(v)) {
            bad("bad number '" + std::string(t) + "'");
        }
        return v;
    };
    expect("solid");
    tok.skipLine();
    std::vector<std::uint32_t> poly;
    bool inSolid = true;
    while (tok.next(t)) {
        if (!inSolid) {
            if (t != "solid") bad("expected 'solid', found '" + std::string(t) + "'");
            tok.skipLine();
            inSolid = true;
            continue;
        }
        if (t == "endsolid") { tok.skipLine(); inSolid = false; continue; }
        if (t != "facet") bad("expected 'facet' or 'endsolid', found '" + std::string(t) + "'");
        expect("normal");
        number(); number(); number();
        expect("outer");
        expect("loop");
        poly.clear();
        for (;;) {
            if (!tok.next(t)) bad("unexpected end of file inside a facet");
            if (t == "endloop") break;
            if (t != "vertex") bad("expected 'vertex' or 'endloop', found '" + std::string(t) + "'");
            const double x = number(), y = number(), z = number();
            poly.push_back(merge.id(Vec3d(x, y, z)));
        }
        if (poly.size() < 3) bad("facet with fewer than 3 vertices");
        expect("endfacet");
        fan(poly, mesh.triangles);
    }
    if (inSolid) bad("missing 'endsolid'");
    return mesh;
}

TriangleMesh readStl(const std::string& path, const std::string& data)
{
    if (data.size() >= 84) {
        std::uint32_t n = 0;
        for (int i = 0; i < 4; ++i) n |= std::uint32_t(static_cast<unsigned char>(data[80 + std::size_t(i)])) << (8 * i);
        if (84 + 50 * std::uint64_t(n) == data.size()) return readStlBinary(path, data, n);
    }
    std::size_t i = 0;
    while (i < data.size() && isSpace(data[i])) ++i;
    if (data.compare(i, 5, "solid") == 0) return readStlAscii(path, data);
    if (data.size() < 84) inputError(path, "", "too short for a binary STL and not an ASCII STL");
    std::uint32_t n = 0;
    for (int k = 0; k < 4; ++k) n |= std::uint32_t(static_cast<unsigned char>(data[80 + std::size_t(k)])) << (8 * k);
    inputError(path, offsetWhere(80), "binary STL with " + std::to_string(n) + " facets should have "
        + std::to_string(84 + 50 * std::uint64_t(n)) + " bytes, but the file has " + std::to_string(data.size()));
}

// --- OFF

/// Lines of an ascii OFF file with '#' comments cut and blank lines skipped, split into tokens.
class OffLines
{
public:
    explicit OffLines(const std::string& data) : mP(data.data()), mEnd(data.data() + data.size()) {}

    /// The next line with data (tokens in @a tok); false at the end of the file.
    bool next(std::vector<std::string_view>& tok)
    {
        const char* q;
        const char* eol;
        while (nextLine(mP, mEnd, q, eol)) {
            ++mLine;
            const char* hash = static_cast<const char*>(std::memchr(q, '#', std::size_t(eol - q)));
            const char* stop = hash ? hash : eol;
            tok.clear();
            while (q < stop) {
                while (q < stop && isBlank(*q)) ++q;
                const char* b = q;
                while (q < stop && !isBlank(*q)) ++q;
                if (q > b) tok.emplace_back(b, std::size_t(q - b));
            }
            if (!tok.empty()) return true;
        }
        return false;
    }
    std::size_t line() const { return mLine; }

private:
    const char* mP;
    const char* mEnd;
    std::size_t mLine = 0;
};

bool offInt(std::string_view t, long long& v)
{
    const char* p = t.data();
    return parseInt(p, t.data() + t.size(), v) && p == t.data() + t.size();
}

bool offDouble(std::string_view t, double& v)
{
    const char* p = t.data();
    return parseDouble(p, t.data() + t.size(), v) && p == t.data() + t.size();
}

TriangleMesh readOff(const std::string& path, const std::string& data)
{
    OffLines lines(data);
    std::vector<std::string_view> tok;
    auto bad = [&](const std::string& what) { inputError(path, lineWhere(std::max<std::size_t>(lines.line(), 1)), what); };
    if (!lines.next(tok)) bad("empty OFF file");
    // header: [C][N]OFF, alone or followed by the counts; or no header at all
    std::size_t k = 0;
    const std::string first(tok[0]);
    const bool hasHeader = first.size() >= 3 && first.compare(first.size() - 3, 3, "OFF") == 0;
    if (hasHeader) {
        if (first != "OFF" && first != "COFF" && first != "NOFF" && first != "CNOFF") {
            bad("unsupported OFF variant '" + first + "' (OFF, COFF, NOFF and CNOFF are read)");
        }
        if (tok.size() > 1 && tok[1] == "BINARY") bad("binary OFF is not supported (ascii only)");
        k = 1;
        if (tok.size() == 1) {
            if (!lines.next(tok)) bad("missing vertex/face counts");
            k = 0;
        }
    }
    long long nv = -1, nf = -1;
    if (!offInt(tok[k], nv)) {
        bad(!hasHeader ? "not an OFF file (no OFF header or counts)" : "missing vertex/face counts");
    }
    if (k + 1 >= tok.size() || !offInt(tok[k + 1], nf) || nv < 0 || nf < 0) bad("bad vertex/face counts");
    if (std::uint64_t(nv) > data.size() || std::uint64_t(nf) > data.size()) {   // each needs a line
        bad("claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) + " faces, but the file has "
            + std::to_string(data.size()) + " bytes");
    }
    if (nv > (long long)std::numeric_limits<std::uint32_t>::max()) bad("too many vertices");

    TriangleMesh mesh;
    mesh.vertices.reserve(std::size_t(nv));
    for (long long i = 0; i < nv; ++i) {
        if (!lines.next(tok)) {
            bad("file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices");
        }
        Vec3d x;
        if (tok.size() < 3) bad("vertex " + std::to_string(i) + " needs three coordinates");
        for (int a = 0; a < 3; ++a) {
            if (!offDouble(tok[std::size_t(a)], x[a]) || !std::isfinite(x[a])) {
                bad("vertex " + std::to_string(i) + ": bad coordinate '" + std::string(tok[std::size_t(a)]) + "'");
            }
        }
        mesh.vertices.push_back(x);
    }
    std::vector<std::uint32_t> poly;
    for (long long f = 0; f < nf; ++f) {
        if (!lines.next(tok)) {
            bad("file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
        }
        long long n = 0;
        if (!offInt(tok[0], n) || n < 3) bad("bad face (needs a corner count >= 3)");
        if (std::uint64_t(n) + 1 > tok.size()) bad("face has fewer indices than its count " + std::to_string(n));
        poly.clear();
        for (long long c = 1; c <= n; ++c) {
            long long v = -1;
            if (!offInt(tok[std::size_t(c)], v)) bad("bad face index '" + std::string(tok[std::size_t(c)]) + "'");
            if (v < 0 || v >= nv) {
                bad("face index " + std::to_string(v) + " out of range [0," + std::to_string(nv) + ")");
            }
            poly.push_back(std::uint32_t(v));
        }
        fan(poly, mesh.triangles);   // anything after the indices (a colour) is ignored
    }
    return mesh;
}

TriangleMesh readData(const std::string& name, const std::string& data, MeshFormat format)
{
    switch (format) {
    case MeshFormat::Obj: return readObj(name, data);
    case MeshFormat::Ply: return readPly(name, data);
    case MeshFormat::Stl: return readStl(name, data);
    case MeshFormat::Off: return readOff(name, data);
    }
    return {};
}

} // namespace

MeshFormat meshFormatFromPath(const std::string& path)
{
    const std::string ext = lowerExtension(path);
    if (ext == ".obj") return MeshFormat::Obj;
    if (ext == ".ply") return MeshFormat::Ply;
    if (ext == ".stl") return MeshFormat::Stl;
    throw Error(Error::Kind::InvalidSetting, "unknown mesh file extension in '" + path
        + "' (known: " + kKnownExtensions + ")");
}

void writeMesh(std::ostream& os, const TriangleMesh& mesh, MeshFormat format)
{
    validateForWriting(mesh);
    if (!mesh.attributes.empty() && format != MeshFormat::Ply) {
        std::string names;
        for (const VertexAttribute& a : mesh.attributes) names += (names.empty() ? "" : ", ") + a.name;
        const char* what = format == MeshFormat::Obj ? "OBJ" : format == MeshFormat::Stl ? "STL" : "OFF";
        throw Error(Error::Kind::InvalidSetting,
                    std::string(what) + " cannot carry vertex attributes (" + names + "); write PLY");
    }
    switch (format) {
    case MeshFormat::Obj: writeObj(os, mesh); break;
    case MeshFormat::Ply: writePly(os, mesh); break;
    case MeshFormat::Stl: writeStl(os, mesh); break;
    case MeshFormat::Off:
        throw Error(Error::Kind::InvalidSetting, std::string("OFF meshes can be read but not written (known: ")
            + kKnownExtensions + ")");
    }
}

void writeMesh(const std::string& path, const TriangleMesh& mesh)
{
    const MeshFormat format = meshFormatFromPath(path);
    validateForWriting(mesh);
    writeFileAtomically(path, [&](std::ostream& os) { writeMesh(os, mesh, format); });
}

TriangleMesh readMesh(const std::string& path)
{
    const std::string ext = lowerExtension(path);
    MeshFormat format;
    if (ext == ".off") {
        format = MeshFormat::Off;
    } else {
        try {
            format = meshFormatFromPath(path);
        } catch (const Error&) {
            throw Error(Error::Kind::InvalidInput, "cannot read mesh '" + path
                + "': unknown extension (known: " + kKnownExtensions + ", .off)");
        }
    }
    return readData(path, loadFile(path), format);
}

TriangleMesh readMesh(std::istream& in, MeshFormat format, const std::string& name)
{
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) inputError(name, "", "read failed");
    return readData(name, data, format);
}

} // namespace vpi
