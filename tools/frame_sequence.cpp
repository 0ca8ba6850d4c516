// frame_sequence.cpp — see frame_sequence.h.
#include "frame_sequence.h"

#include "vdb_particle_iso/error.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <system_error>

namespace vpi {
namespace frames {

namespace {

namespace fs = std::filesystem;

/// The most frames a list may hold: a typo such as "1-100000000" is refused, not expanded.
constexpr long long kMaxFrames = 1000000;

[[noreturn]] void settingError(const std::string& message)
{
    throw Error(Error::Kind::InvalidSetting, message);
}

bool isDigit(char c) { return c >= '0' && c <= '9'; }

/// A token starting at @a text[i]: its length and width (0: unpadded), or length 0.
struct Token
{
    std::size_t length = 0;
    int width = 0;
};

Token tokenAt(const std::string& text, std::size_t i, const std::string& option)
{
    Token t;
    const auto digitsFrom = [&](std::size_t j) {
        std::size_t k = j;
        while (k < text.size() && isDigit(text[k])) ++k;
        return k;
    };
    const auto width = [&](std::size_t from, std::size_t to) {
        if (to - from > 3) settingError(option + " '" + text + "': a frame token pads to at most 999 digits");
        return from == to ? 0 : std::stoi(text.substr(from, to - from));
    };
    if (text[i] == '#') {
        std::size_t k = i;
        while (k < text.size() && text[k] == '#') ++k;
        t.length = k - i;
        t.width = int(t.length);
    } else if (text.compare(i, 3, "${F") == 0) {
        const std::size_t k = digitsFrom(i + 3);
        if (k < text.size() && text[k] == '}') {
            t.length = k + 1 - i;
            t.width = width(i + 3, k);
        }
    } else if (text.compare(i, 2, "$F") == 0) {
        const std::size_t k = digitsFrom(i + 2);
        if (k == i + 2 && k < text.size() && (std::isalpha(static_cast<unsigned char>(text[k])) || text[k] == '_')) {
            std::size_t end = k;
            while (end < text.size() && (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '_')) ++end;
            settingError(option + " '" + text + "': '" + text.substr(i, end - i) +
                         "' is not a frame number (use $F or $F4)");
        }
        t.length = k - i;
        t.width = width(i + 2, k);
    } else if (text[i] == '%') {
        std::size_t k = i + 1;
        const bool zero = k < text.size() && text[k] == '0';
        if (zero) ++k;
        const std::size_t end = digitsFrom(k);
        if (end < text.size() && text[end] == 'd' && (zero || end == k)) {
            t.length = end + 1 - i;
            t.width = width(k, end);
        }
    }
    return t;
}

/// Parse all of @a s as an integer that fits an int.
bool readInt(const std::string& s, long long& value)
{
    std::size_t i = s.size() > 1 && s[0] == '-' ? 1 : 0;
    if (i == s.size() || s.size() - i > 10) return false;
    for (std::size_t k = i; k < s.size(); ++k) {
        if (!isDigit(s[k])) return false;
    }
    value = std::stoll(s);
    return value >= INT_MIN && value <= INT_MAX;
}

std::string fileName(const std::string& path)
{
    const std::size_t slash = path.rfind('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

} // namespace

Pattern::Pattern(const std::string& text, const std::string& option) : mText(text)
{
    for (std::size_t i = 0; i < text.size();) {
        const Token t = tokenAt(text, i, option);
        if (t.length == 0) {
            ++i;
            continue;
        }
        if (mHasToken) {
            settingError(option + " '" + text + "': more than one frame token ('" + mToken +
                         "' and '" + text.substr(i, t.length) + "')");
        }
        mHasToken = true;
        mToken = text.substr(i, t.length);
        mWidth = t.width;
        mPrefix = text.substr(0, i);
        mSuffix = text.substr(i + t.length);
        i += t.length;
    }
}

std::string Pattern::name(int frame) const
{
    if (!mHasToken) return mText;
    char digits[1024];
    std::snprintf(digits, sizeof(digits), "%0*d", mWidth, frame);
    return mPrefix + digits + mSuffix;
}

std::optional<int> Pattern::match(const std::string& name) const
{
    if (!mHasToken || name.size() <= mPrefix.size() + mSuffix.size() ||
        name.compare(0, mPrefix.size(), mPrefix) != 0 ||
        name.compare(name.size() - mSuffix.size(), mSuffix.size(), mSuffix) != 0) {
        return std::nullopt;
    }
    long long frame = 0;
    if (!readInt(name.substr(mPrefix.size(), name.size() - mPrefix.size() - mSuffix.size()), frame)) {
        return std::nullopt;
    }
    // Only the frame's own spelling: "7" is not frame 7 of "####", "0007" not of "$F".
    if (this->name(int(frame)) != name) return std::nullopt;
    return int(frame);
}

std::vector<int> Pattern::framesOnDisk() const
{
    std::vector<int> found;
    if (!mHasToken) return found;
    const std::size_t slash = mPrefix.rfind('/');
    const std::string folder = slash == std::string::npos ? "" : mPrefix.substr(0, slash + 1);
    std::error_code ec;
    for (fs::directory_iterator it(folder.empty() ? "." : folder, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string path = folder + it->path().filename().string();
        if (const std::optional<int> f = match(path); f && !it->is_directory(ec)) found.push_back(*f);
    }
    std::sort(found.begin(), found.end());
    return found;
}

std::vector<int> parseFrameList(const std::string& text, const std::string& option)
{
    const auto bad = [&](const std::string& why) {
        settingError(option + " '" + text + "': " + why + " (frame lists read 1-240, 1-240x2, 1,5,10-20)");
    };
    if (text.empty()) bad("no frame");
    std::vector<int> frames;
    std::size_t start = 0;
    while (start <= text.size()) {
        std::size_t comma = text.find(',', start);
        if (comma == std::string::npos) comma = text.size();
        const std::string item = text.substr(start, comma - start);
        start = comma + 1;
        if (item.empty()) bad("an empty item");
        // FIRST[-LAST[xSTEP]]; a '-' after the first character separates the range.
        const std::size_t dash = item.find('-', 1);
        const std::size_t x = item.find('x');
        long long first = 0, last = 0, step = 1;
        if (dash == std::string::npos) {
            if (x != std::string::npos) bad("'" + item + "': a step needs a range (FIRST-LASTxSTEP)");
            if (!readInt(item, first)) bad("'" + item + "' is not a frame number");
            last = first;
        } else {
            const std::string a = item.substr(0, dash);
            const std::string b = item.substr(dash + 1, x == std::string::npos ? std::string::npos : x - dash - 1);
            if (!readInt(a, first) || !readInt(b, last)) bad("'" + item + "' is not a range of frame numbers");
            if (x != std::string::npos && !readInt(item.substr(x + 1), step)) bad("'" + item + "': the step is not a number");
            if (step < 1) bad("'" + item + "': the step must be at least 1");
            if (last < first) bad("'" + item + "' runs backwards");
        }
        if ((last - first) / step + 1 + (long long)frames.size() > kMaxFrames) {
            bad("more than " + std::to_string(kMaxFrames) + " frames");
        }
        for (long long f = first; f <= last; f += step) frames.push_back(int(f));
        if (comma == text.size()) break;
    }
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    return frames;
}

std::vector<int> gaps(const std::vector<int>& found)
{
    std::vector<int> missing;
    if (found.size() < 2) return missing;
    long long step = 0;
    for (std::size_t i = 1; i < found.size(); ++i) step = std::gcd(step, (long long)found[i] - found[i - 1]);
    std::size_t k = 0;
    for (long long f = found.front(); f <= found.back(); f += step) {
        while (k < found.size() && found[k] < f) ++k;
        if (k == found.size() || found[k] != f) missing.push_back(int(f));
        if ((long long)missing.size() == kMaxFrames) break;
    }
    return missing;
}

std::string describeFrames(const std::vector<int>& frames)
{
    std::string out;
    for (std::size_t i = 0; i < frames.size();) {
        std::size_t j = i;
        while (j + 1 < frames.size() && (long long)frames[j + 1] == (long long)frames[j] + 1) ++j;
        if (!out.empty()) out += ", ";
        out += std::to_string(frames[i]);
        if (j > i) out += "-" + std::to_string(frames[j]);
        i = j + 1;
    }
    return out;
}

bool isFolder(const std::string& path)
{
    std::error_code ec;
    return !path.empty() && (path.back() == '/' || fs::is_directory(path, ec));
}

std::string inFolder(const std::string& folder, const std::string& input, const std::string& suffix)
{
    std::string stem = fileName(input);
    const std::size_t dot = stem.rfind('.');
    if (dot != std::string::npos && dot > 0) stem.erase(dot);
    return folder + (folder.back() == '/' ? "" : "/") + stem + suffix;
}

std::optional<int> frameOfName(const std::string& path)
{
    const std::string name = fileName(path);
    std::size_t end = name.size();
    while (end > 0 && !isDigit(name[end - 1])) --end;
    if (end == 0) return std::nullopt;
    std::size_t begin = end;
    while (begin > 0 && isDigit(name[begin - 1])) --begin;
    if (begin > 0 && name[begin - 1] == '-' &&
        (begin == 1 || !std::isalnum(static_cast<unsigned char>(name[begin - 2])))) {
        --begin;
    }
    long long frame = 0;
    if (!readInt(name.substr(begin, end - begin), frame)) return std::nullopt;
    return int(frame);
}

int chunkIndex(std::optional<int> chunk, int chunks, const char* taskId)
{
    if (chunks == 0) {
        if (chunk) settingError("--chunk needs --chunks N, the number of chunks");
        return 0;
    }
    const std::string range = "chunks are numbered 0 to " + std::to_string(chunks - 1) +
                              " (--chunks " + std::to_string(chunks) + ")";
    if (chunk) {
        if (*chunk < 0 || *chunk >= chunks) settingError("--chunk " + std::to_string(*chunk) + ": " + range);
        return *chunk;
    }
    if (!taskId) {
        settingError("--chunks " + std::to_string(chunks) + " needs --chunk K (0 to " +
                     std::to_string(chunks - 1) + ") or SLURM_ARRAY_TASK_ID from a Slurm job array");
    }
    long long id = 0;
    if (!readInt(taskId, id)) settingError(std::string("SLURM_ARRAY_TASK_ID '") + taskId + "' is not a chunk number");
    if (id < 0 || id >= chunks) {
        settingError("SLURM_ARRAY_TASK_ID " + std::to_string(id) + ": " + range + "; submit with --array=0-" +
                     std::to_string(chunks - 1));
    }
    return int(id);
}

std::pair<std::size_t, std::size_t> chunkSpan(std::size_t count, int chunk, int chunks)
{
    if (chunks < 1 || chunk < 0 || chunk >= chunks) {
        throw Error(Error::Kind::Internal, "chunkSpan: chunk " + std::to_string(chunk) + " of " + std::to_string(chunks));
    }
    if (std::size_t(chunks) > count) {
        settingError("--chunks " + std::to_string(chunks) + ": more chunks than the " + std::to_string(count) +
                     (count == 1 ? " frame" : " frames"));
    }
    const std::size_t n = std::size_t(chunks), k = std::size_t(chunk);
    const std::size_t small = count / n, longer = count % n;   // the first `longer` chunks hold one more
    const std::size_t first = k * small + std::min(k, longer);
    return {first, first + small + (k < longer ? 1 : 0)};
}

} // namespace frames
} // namespace vpi
