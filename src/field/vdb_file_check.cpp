#include "field/vdb_file_check.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/io/DelayedLoadMetadata.h>
#include <openvdb/openvdb.h>

#include <dlfcn.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

namespace vpi::detail {

namespace {

/// @a text as it may stand in a one-line message: at most 40 characters, unprintable bytes as
/// \xNN.
std::string shown(const std::string& text)
{
    std::string out;
    for (std::size_t i = 0; i < text.size() && i < 40; ++i) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        if (c >= 0x20 && c < 0x7f && c != '\\') {
            out += char(c);
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", c);
            out += buf;
        }
    }
    if (text.size() > 40) out += "...";
    return "'" + out + "'";
}

/// Little-endian reads from the file with a cursor; every length is checked against the bytes
/// left before anything is read or skipped.
class Reader
{
public:
    Reader(const std::string& path) : mPath(path), mIn(path, std::ios::binary)
    {
        if (!mIn)
            throw Error(Error::Kind::InvalidInput, "cannot open '" + path + "': " + std::strerror(errno));
        mIn.seekg(0, std::ios::end);
        mSize = static_cast<std::uint64_t>(mIn.tellg());
        mIn.seekg(0, std::ios::beg);
    }

    [[noreturn]] void fail(const std::string& what) const
    {
        throw Error(Error::Kind::InvalidInput, "'" + mPath + "' is not a readable VDB file (" + what +
                                            "); the file is corrupt or truncated");
    }

    std::uint64_t size() const { return mSize; }
    std::uint64_t pos() const { return mPos; }
    std::uint64_t left() const { return mSize - mPos; }

    /// Refuse unless @a n bytes are left for @a what.
    void need(std::uint64_t n, const std::string& what) const
    {
        if (n > left()) {
            std::ostringstream os;
            os << what << " at byte " << mPos << " needs " << n << " bytes, " << left()
               << " are left";
            fail(os.str());
        }
    }

    void bytes(void* dst, std::uint64_t n, const std::string& what)
    {
        need(n, what);
        mIn.read(static_cast<char*>(dst), static_cast<std::streamsize>(n));
        if (!mIn) fail("read error in " + what);
        mPos += n;
    }
    template<typename T> T get(const std::string& what)
    {
        T v;
        bytes(&v, sizeof(T), what);
        return v;
    }
    void skip(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        mPos += n;
        mIn.seekg(static_cast<std::streamoff>(mPos), std::ios::beg);
    }
    void seek(std::int64_t to, const std::string& what)
    {
        if (to < 0 || std::uint64_t(to) > mSize) {
            std::ostringstream os;
            os << what << " points to byte " << to << " of " << mSize;
            fail(os.str());
        }
        mPos = std::uint64_t(to);
        mIn.seekg(static_cast<std::streamoff>(mPos), std::ios::beg);
    }
    /// openvdb::readString(): a 32-bit length, then the characters.
    std::string string(const std::string& what)
    {
        const std::uint32_t n = get<std::uint32_t>(what + " (length)");
        std::string s(0, '\0');
        need(n, what);
        s.resize(n);
        if (n) bytes(&s[0], n, what);
        return s;
    }
    void skipString(const std::string& what) { skip(get<std::uint32_t>(what + " (length)"), what); }

private:
    std::string mPath;
    std::ifstream mIn;
    std::uint64_t mSize = 0;
    std::uint64_t mPos = 0;
};

/// One array of io::DelayedLoadMetadata (@a count elements of @a elemBytes each) whose stored
/// size is @a bytes: Blosc-compressed when @a bytes > 0 (the buffer's header gives its sizes,
/// which the reader trusts), else raw. Adds what it reads to @a total as readValue() counts it.
void checkDelayedLoadArray(Reader& in, const std::string& what, std::uint32_t count,
                           std::uint64_t elemBytes, std::uint32_t bytes, std::uint64_t& total)
{
    if (bytes == 0) {
        in.skip(count * elemBytes, what);
        total += count * elemBytes;
        return;
    }
    // Blosc's header: version, flags and type size (4 bytes), then the uncompressed size, the
    // block size and the compressed size (32 bits each).
    unsigned char header[16];
    if (bytes < sizeof header) in.fail(what + " is shorter than a Blosc header");
    in.bytes(header, sizeof header, what);
    std::uint32_t sizes[3];
    std::memcpy(sizes, header + 4, sizeof sizes);
    // The writer pads an array of under 128 bytes to 128 before compressing it.
    const std::uint64_t raw = count * elemBytes;
    if (sizes[0] < raw || sizes[0] > std::max<std::uint64_t>(raw, 128) || sizes[2] != bytes)
        in.fail(what + " has a Blosc header whose sizes disagree with its element count");
    in.skip(bytes - sizeof header, what);
    total += bytes;
}

/// io::DelayedLoadMetadata::readValue(): an element count, a mask array and a size array.
void checkDelayedLoad(Reader& in, const std::string& item, std::uint32_t numBytes)
{
    if (numBytes == 0) return;
    std::uint64_t total = 3 * 4;   // as the reader counts: not the second array's size field
    const std::uint32_t count = in.get<std::uint32_t>(item + " count");
    if (count > in.size()) in.fail(item + " counts more leaf nodes than the file has bytes");
    const std::uint32_t maskBytes = in.get<std::uint32_t>(item + " mask size");
    checkDelayedLoadArray(in, item + " mask", count, 1, maskBytes, total);
    const std::uint32_t bytes = in.get<std::uint32_t>(item + " sizes size");
    if (bytes != 0xffffffffu) checkDelayedLoadArray(in, item + " sizes", count, 8, bytes, total);
    if (total < numBytes) in.skip(numBytes - total, item);
}

/// MetaMap::readMeta(): a count, then per item its name, type name, byte count and value.
void checkMetaMap(Reader& in, const std::string& where)
{
    const std::uint32_t count = in.get<std::uint32_t>(where + " metadata count");
    // An item takes at least 12 bytes (three 32-bit lengths).
    if (std::uint64_t(count) * 12 > in.left()) {
        std::ostringstream os;
        os << where << " metadata claims " << count << " items, " << in.left() << " bytes are left";
        in.fail(os.str());
    }
    for (std::uint32_t i = 0; i < count; ++i) {
        const std::string name = in.string(where + " metadata name");
        const std::string item = where + " metadata " + shown(name);
        const std::string type = in.string(item + " type name");
        const std::uint32_t numBytes = in.get<std::uint32_t>(item + " size");
        // The reader reads a string's and an unknown type's stored size, and the fixed size of
        // any other registered type whatever the stored size says.
        if (type == openvdb::io::DelayedLoadMetadata::staticTypeName() &&
            openvdb::Metadata::isRegisteredType(type)) {
            checkDelayedLoad(in, item, numBytes);
            continue;
        }
        std::uint64_t n = numBytes;
        if (type != openvdb::StringMetadata::staticTypeName() &&
            openvdb::Metadata::isRegisteredType(type))
            n = openvdb::Metadata::createMetadata(type)->size();
        in.skip(n, item + " of type " + shown(type));
    }
}

/// Bytes math::MapBase::read() takes for the maps of fixed size (0 for others).
std::uint64_t mapBytes(const std::string& type)
{
    namespace m = openvdb::math;
    if (type == m::AffineMap::mapType() || type == m::UnitaryMap::mapType()) return 16 * 8;
    if (type == m::ScaleMap::mapType() || type == m::UniformScaleMap::mapType()) return 5 * 3 * 8;
    if (type == m::ScaleTranslateMap::mapType() || type == m::UniformScaleTranslateMap::mapType())
        return 6 * 3 * 8;
    if (type == m::TranslationMap::mapType()) return 3 * 8;
    return 0;
}

/// math::Transform::read() (format 219 on): the map's type name, then the map.
void checkTransform(Reader& in, const std::string& where, std::uint32_t version, int depth = 0)
{
    const std::string type = in.string(where + " transform type");
    if (version < openvdb::OPENVDB_FILE_VERSION_NEW_TRANSFORM) {
        // Old transforms: only the linear one has a fixed size; the legacy frustum is left to
        // OpenVDB.
        if (type == "LinearTransform") in.skip(6 * 4 + 4 * 16 * 8, where + " transform");
        return;
    }
    if (!openvdb::math::MapRegistry::isRegistered(type))
        in.fail(where + " has a transform of unknown type " + shown(type));
    if (type == openvdb::math::NonlinearFrustumMap::mapType()) {
        if (depth > 0) in.fail(where + " has a frustum transform inside a frustum transform");
        const bool intBox = version < openvdb::OPENVDB_FILE_VERSION_FLOAT_FRUSTUM_BBOX;
        const std::uint64_t box = intBox ? 6 * 4 : 6 * 8;
        in.skip(box + 2 * 8, where + " frustum transform");
        checkTransform(in, where + " frustum", version, depth + 1);
        return;
    }
    const std::uint64_t n = mapBytes(type);
    std::vector<double> values(n / 8);
    in.bytes(values.data(), n, where + " transform " + shown(type));
    for (double v : values)
        if (!std::isfinite(v)) in.fail(where + " has a transform with a non-finite value");
    if (n == 5 * 3 * 8 || n == 6 * 3 * 8) {
        // The scale maps store their scale, voxel size and inverse scale separately: a
        // transform that maps index to world with one and back with another is corrupt.
        const double* s = values.data() + (n == 6 * 3 * 8 ? 3 : 0);
        for (int a = 0; a < 3; ++a) {
            const double scale = s[a], voxel = s[3 + a], inverse = s[6 + a];
            if (!(std::abs(scale * inverse - 1.0) < 1e-6 &&
                  std::abs(std::abs(scale) - voxel) <= 1e-6 * voxel))
                in.fail(where +
                        " has a scale transform whose scale, voxel size and inverse disagree");
        }
    }
}

/// The value size of the scalar grid types whose tree header is checked (0 for others).
std::uint64_t scalarValueBytes(const std::string& gridType)
{
    if (gridType == openvdb::FloatGrid::gridType()) return 4;
    if (gridType == openvdb::DoubleGrid::gridType()) return 8;
    return 0;
}

/// The tree of a float or double grid (format 222 on), node by node as Tree::readTopology()
/// and readBuffers() read it, every chunk of values checked as io::readCompressedValues() and
/// readData() read it: OpenVDB reads an uncompressed chunk of the size the file states into a
/// buffer of the size the node needs before comparing the two, and trusts a Blosc header's
/// compressed size.
struct TreeWalk
{
    Reader& in;
    const std::string& where;
    std::uint32_t compression;
    std::uint64_t valueBytes;   // sizeof(ValueType)
    bool half;                  // values saved as half floats
    std::vector<std::uint16_t> leafActive;   // per leaf in file order: its active voxels

    /// A chunk of @a bytes bytes of values, compressed or not.
    void chunk(std::uint64_t bytes)
    {
        using namespace openvdb::io;
        if (!(compression & (COMPRESS_BLOSC | COMPRESS_ZIP))) {
            in.skip(bytes, where + " values");
            return;
        }
        const std::int64_t n = in.get<std::int64_t>(where + " value chunk size");
        if (n <= 0) {
            if (std::uint64_t(-n) != bytes) {
                std::ostringstream os;
                os << where << " has a chunk of " << -n << " bytes of values where " << bytes
                   << " belong";
                in.fail(os.str());
            }
            in.skip(bytes, where + " values");
            return;
        }
        if (compression & COMPRESS_BLOSC) {
            // Blosc's header: 4 bytes, then the uncompressed, block and compressed sizes.
            std::uint32_t header[4];
            if (n < std::int64_t(sizeof header))
                in.fail(where + " has a value chunk shorter than its header");
            in.bytes(header, sizeof header, where + " value chunk");
            // Blosc reads as many compressed bytes as its header says.
            if (header[3] > std::uint64_t(n)) {
                std::ostringstream os;
                os << where << " has a compressed chunk of " << n << " bytes whose header claims "
                   << header[3];
                in.fail(os.str());
            }
            in.skip(std::uint64_t(n) - sizeof header, where + " value chunk");
        } else {
            in.skip(std::uint64_t(n), where + " value chunk");
        }
    }

    /// io::readCompressedValues() of @a count values of which @a active are active.
    void values(std::uint64_t count, std::uint64_t active)
    {
        const std::int8_t meta = in.get<std::int8_t>(where + " value chunk flags");
        if (meta < 0 || meta > 6) in.fail(where + " has an unknown value compression flag");
        // 2, 4: one inactive value; 5: two; 3, 4, 5: a selection mask; 6: every value stored.
        if (meta == 2 || meta == 4 || meta == 5) in.skip(valueBytes, where + " inactive value");
        if (meta == 5) in.skip(valueBytes, where + " inactive value");
        if (meta == 3 || meta == 4 || meta == 5) in.skip(count / 8, where + " selection mask");
        const bool maskCompressed = compression & openvdb::io::COMPRESS_ACTIVE_MASK;
        const std::uint64_t stored = maskCompressed && meta != 6 ? active : count;
        if (half && stored == 0) return;   // HalfReader reads nothing then
        chunk(stored * (half ? 2 : valueBytes));
    }

    /// An internal node of 2^(3 log2dim) values: child mask, value mask, values, children.
    void internal(int log2dim)
    {
        const std::size_t words = (std::size_t(1) << (3 * log2dim)) / 64;
        std::vector<std::uint64_t> childMask(words), valueMask(words);
        in.bytes(childMask.data(), words * 8, where + " node child mask");
        in.bytes(valueMask.data(), words * 8, where + " node value mask");
        std::uint64_t active = 0;
        for (std::uint64_t w : valueMask) active += std::uint64_t(__builtin_popcountll(w));
        values(words * 64, active);
        for (std::size_t w = 0; w < words; ++w)
            for (std::uint64_t bits = childMask[w]; bits; bits &= bits - 1) {
                if (log2dim == 5) {
                    internal(4);
                    continue;
                }
                std::uint64_t leafMask[8];
                in.bytes(leafMask, sizeof leafMask, where + " leaf value mask");
                std::uint16_t on = 0;
                for (std::uint64_t m : leafMask) on = std::uint16_t(on + __builtin_popcountll(m));
                leafActive.push_back(on);
            }
    }
};

/// One grid from its position (GridDescriptor::getGridPos()): compression flags, metadata,
/// transform and, for a float or double grid that is not an instance, the tree: its root's
/// counts must fit before @a blockPos, and the whole tree (format 222 on) before @a endPos.
void checkGrid(Reader& in, const std::string& where, std::uint32_t version,
               const std::string& gridType, bool half, bool instance, std::uint64_t blockPos,
               std::uint64_t endPos)
{
    std::uint32_t compression = 0;
    if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        compression = in.get<std::uint32_t>(where + " compression flags");
    checkMetaMap(in, where);
    if (version < openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING) return;   // topology first
    checkTransform(in, where, version);
    const std::uint64_t valueBytes = scalarValueBytes(gridType);
    if (instance || valueBytes == 0 || version < openvdb::OPENVDB_FILE_VERSION_ROOTNODE_MAP) return;

    // Tree::readTopology(): the buffer count (always 1), the root's background, tile count and
    // child count; a tile takes its origin, value and state, a child its origin and at least an
    // internal node's two masks of 32^3 bits.
    const std::int32_t buffers = in.get<std::int32_t>(where + " tree header");
    if (buffers != 1) {
        std::ostringstream os;
        os << where << " has a tree with " << buffers << " buffers (OpenVDB reads only 1)";
        in.fail(os.str());
    }
    in.skip(valueBytes, where + " background value");
    const std::uint32_t tiles = in.get<std::uint32_t>(where + " root tile count");
    const std::uint32_t children = in.get<std::uint32_t>(where + " root child count");
    const std::uint64_t need = std::uint64_t(tiles) * (12 + valueBytes + 1) +
                               std::uint64_t(children) * (12 + 2 * 4096);
    const std::uint64_t room = blockPos > in.pos() ? blockPos - in.pos() : 0;
    if (need > room) {
        std::ostringstream os;
        os << where << " has a root of " << tiles << " tiles and " << children
           << " children, which need " << need << " bytes; its topology has " << room;
        in.fail(os.str());
    }
    if (version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) return;

    TreeWalk walk{in, where, compression, valueBytes, half, {}};
    in.skip(std::uint64_t(tiles) * (12 + valueBytes + 1), where + " root tiles");
    for (std::uint32_t c = 0; c < children; ++c) {
        in.skip(12, where + " root child origin");
        walk.internal(5);
    }
    // The leaves' buffers follow the topology: each its value mask (as in the topology) and its
    // values.
    for (const std::uint16_t active : walk.leafActive) {
        in.skip(64, where + " leaf value mask");
        walk.values(512, active);
    }
    if (in.pos() > endPos) in.fail(where + " has a tree that overruns its data");
}

/// What OpenVDB's reader logs (its warnings go to stdout by default) goes to stderr: Debian's
/// libopenvdb logs through log4cplus, configured here through log4cplus's C interface when the
/// process has it (no log4cplus headers are needed).
void routeOpenVdbLog()
{
    static std::once_flag once;
    std::call_once(once, [] {
        using Configure = int (*)(const char*);
        auto configure =
            reinterpret_cast<Configure>(dlsym(RTLD_DEFAULT, "log4cplus_str_reconfigure"));
        if (!configure) return;
        configure("log4cplus.logger.openvdb=WARN, VPI\n"
                  "log4cplus.additivity.openvdb=false\n"
                  "log4cplus.appender.VPI=log4cplus::ConsoleAppender\n"
                  "log4cplus.appender.VPI.logToStdErr=true\n"
                  "log4cplus.appender.VPI.layout=log4cplus::PatternLayout\n"
                  "log4cplus.appender.VPI.layout.ConversionPattern=openvdb: %p: %m%n\n");
    });
}

} // namespace

void checkVdbFile(const std::string& path)
{
    routeOpenVdbLog();
    Reader in(path);

    // Archive::readHeader().
    std::int64_t magic = 0;
    if (in.size() >= 8) magic = in.get<std::int64_t>("magic number");
    if (magic != openvdb::OPENVDB_MAGIC) in.fail("no VDB magic number");
    std::uint32_t version = in.get<std::uint32_t>("file format version");
    if (version > openvdb::OPENVDB_FILE_VERSION) {
        std::ostringstream os;
        os << "file format version " << version << "; this OpenVDB reads up to "
           << openvdb::OPENVDB_FILE_VERSION;
        in.fail(os.str());
    }
    if (version < 211) {
        const std::uint32_t minor = in.get<std::uint32_t>("file format version");
        const std::uint32_t patch = in.get<std::uint32_t>("file format version");
        version = 100 * version + 10 * minor + patch;
    }
    if (version < 211 || version > openvdb::OPENVDB_FILE_VERSION) {
        std::ostringstream os;
        os << "file format version " << version;
        in.fail(os.str());
    }
    in.skip(8, "library version");
    bool hasGridOffsets = true;
    if (version >= 212) hasGridOffsets = in.get<char>("grid offsets flag") != 0;
    if (version >= openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION &&
        version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        in.skip(1, "compression flag");
    if (version >= openvdb::OPENVDB_FILE_VERSION_BOOST_UUID) {
        // 36 characters: hexadecimal digits, with hyphens at 8, 13, 18 and 23.
        char uuid[36];
        in.bytes(uuid, sizeof uuid, "UUID");
        for (int i = 0; i < 36; ++i) {
            const bool hyphen = i == 8 || i == 13 || i == 18 || i == 23;
            if (hyphen ? uuid[i] != '-' : !std::isxdigit(static_cast<unsigned char>(uuid[i])))
                in.fail("malformed UUID in the file header");
        }
    } else {
        in.skip(16, "UUID");
    }

    checkMetaMap(in, "file");

    // The grid descriptors (GridDescriptor::read()), each followed by its grid.
    const std::int32_t gridCount = in.get<std::int32_t>("grid count");
    // A descriptor takes at least three 32-bit lengths and three 64-bit offsets.
    if (gridCount < 0 || std::uint64_t(gridCount) * 36 > in.left()) {
        std::ostringstream os;
        os << "grid count " << gridCount << " with " << in.left() << " bytes left";
        in.fail(os.str());
    }
    for (std::int32_t g = 0; g < gridCount; ++g) {
        std::ostringstream label;
        label << "grid " << g;
        const std::string uniqueName = in.string(label.str() + " name");
        const std::string where = "grid " + shown(uniqueName);
        std::string type = in.string(where + " type name");
        const std::string suffix = "_HalfFloat";   // GridDescriptor's suffix for half floats
        const bool half = type.size() > suffix.size() &&
                          type.compare(type.size() - suffix.size(), suffix.size(), suffix) == 0;
        if (half) type.erase(type.size() - suffix.size());
        bool instance = false;
        if (version >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING)
            instance = !in.string(where + " instance parent name").empty();
        if (!openvdb::GridBase::isRegistered(type))
            in.fail(where + " is of unknown type " + shown(type));
        const std::int64_t gridPos = in.get<std::int64_t>(where + " offsets");
        const std::int64_t blockPos = in.get<std::int64_t>(where + " offsets");
        const std::int64_t endPos = in.get<std::int64_t>(where + " offsets");
        if (!hasGridOffsets) {
            // A stream without offsets holds its grids inline: only the first one's header can
            // be reached without reading its tree.
            checkGrid(in, where, version, type, half, instance, in.size(), in.size());
            return;
        }
        // An instance has no tree, and its block offset is 0.
        const std::int64_t here = std::int64_t(in.pos());
        const std::int64_t dataPos = instance ? endPos : blockPos;
        if (!(here <= gridPos && gridPos <= dataPos && dataPos <= endPos &&
              std::uint64_t(endPos) <= in.size())) {
            std::ostringstream os;
            os << where << " has offsets " << gridPos << ", " << blockPos << ", " << endPos
               << " outside bytes " << here << " to " << in.size();
            in.fail(os.str());
        }
        in.seek(gridPos, where);
        checkGrid(in, where, version, type, half, instance, std::uint64_t(dataPos),
                  std::uint64_t(endPos));
        in.seek(endPos, where);
    }
}

std::unique_ptr<openvdb::io::File> openCheckedVdbFile(const std::string& path, openvdb::GridPtrVec& metas)
{
    checkVdbFile(path);   // bounds what OpenVDB's reader may allocate
    {
        std::ifstream probe(path, std::ios::binary);
        if (!probe) {
            throw Error(Error::Kind::InvalidInput, "cannot open '" + path + "': " + std::strerror(errno));
        }
    }
    auto file = std::make_unique<openvdb::io::File>(path);
    try {
        file->open(/*delayLoad=*/false);
        metas = *file->readAllGridMetadata();
    } catch (const std::exception& e) {
        throw Error(Error::Kind::InvalidInput, "'" + path + "' is not a readable VDB file (" + e.what() + ")");
    }
    return file;
}

std::string valueTypeName(const openvdb::GridBase& grid)
{
    const std::string t = grid.valueType();
    if (t == "ValueMask") return "mask";
    return t;
}

std::string listGrids(const openvdb::GridPtrVec& grids, bool scalarOnly)
{
    std::ostringstream os;
    int n = 0;
    for (const auto& g : grids) {
        if (scalarOnly && !isScalarGridType(g->type())) continue;
        if (n++) os << ", ";
        os << "'" << g->getName() << "' (" << valueTypeName(*g) << ")";
    }
    return n == 0 ? std::string("none") : os.str();
}

} // namespace vpi::detail
