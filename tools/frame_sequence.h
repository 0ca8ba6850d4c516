// frame_sequence.h — frame-numbered file names and frame lists, as the command reads them.
//
// A name holds at most one frame token, in the conventions of the field: Houdini's $F (no
// padding) and $F4 (${F}, ${F4}), Nuke's and Katana's #### (one # per digit), printf's %d and
// %04d. A frame is written as printf's %0Nd writes it: a negative frame's sign counts in the
// width ("-003" for -3 at 4). A frame list (--frames) is a comma-separated list of frames and
// ranges, a range with an optional step: "1-240", "1-240x2", "1,5,10-20", "-10--1". A farm runs
// a batch in chunks (--chunk K --chunks N): runs of consecutive frames, numbered from 0.
//
// Errors are vpi::Error (Kind::InvalidSetting) naming the option they came from.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace vpi {
namespace frames {

/// A file name with at most one frame token.
class Pattern
{
public:
    /// Parse @a text; @a option names it in errors ("-o", "input"). Throws Error (InvalidSetting)
    /// for a name with two tokens or a variable of Houdini's that is not a frame number ($FF).
    Pattern(const std::string& text, const std::string& option);

    bool hasToken() const { return mHasToken; }
    /// The name as given.
    const std::string& text() const { return mText; }
    /// The token as written ("$F4", "####", "%04d"); "" without one.
    const std::string& token() const { return mToken; }
    /// The name of @a frame (the name itself without a token).
    std::string name(int frame) const;
    /// The frame whose name is @a name, if it is one.
    std::optional<int> match(const std::string& name) const;
    /// The frames whose files exist, in increasing order (a token in the folder part of the
    /// name is not expanded: it must be in the file name).
    std::vector<int> framesOnDisk() const;

private:
    std::string mText, mPrefix, mSuffix, mToken;
    bool mHasToken = false;
    int mWidth = 0;   // the smallest number of characters of a frame; 0: as many as it takes
};

/// The frames of a frame list (header comment), each once, in increasing order. Throws
/// Error (InvalidSetting) naming @a option for a malformed list ("10-1", "1-x", "0x0").
std::vector<int> parseFrameList(const std::string& text, const std::string& option = "--frames");

/// The frames from the first to the last of @a found (in increasing order) at their common step
/// (the greatest common divisor of their differences), that @a found lacks (at most a million).
std::vector<int> gaps(const std::vector<int>& found);

/// @a frames (in increasing order) written as a frame list: "7, 9-11".
std::string describeFrames(const std::vector<int>& frames);

/// The folder form of an output option: a name ending in '/' or an existing directory.
bool isFolder(const std::string& path);

/// The output of @a input in folder @a folder: the input's file name without its extension,
/// then @a suffix ("meshes/" + "smoke.0001.vdb" + ".obj" -> "meshes/smoke.0001.obj").
std::string inFolder(const std::string& folder, const std::string& input, const std::string& suffix);

/// The frame number of a file name without a token: the last run of digits in its file name
/// (a '-' just before it when that is not preceded by a letter or digit); none without digits.
std::optional<int> frameOfName(const std::string& path);

/// The chunk to run, from 0 to @a chunks - 1: @a chunk (--chunk) when given, else the value of
/// the environment variable SLURM_ARRAY_TASK_ID, @a taskId (null when unset); @a chunks is 0
/// when --chunks is not given. Throws Error (InvalidSetting) naming --chunk, --chunks or
/// SLURM_ARRAY_TASK_ID for a chunk that is missing, out of range or not a number.
int chunkIndex(std::optional<int> chunk, int chunks, const char* taskId);

/// The indices [first, last) of chunk @a chunk when @a count frames split into @a chunks runs
/// of consecutive frames, as equal as possible, the longer ones first (10 in 4: 3, 3, 2, 2).
/// Throws Error (InvalidSetting) naming --chunks when there are more chunks than frames.
std::pair<std::size_t, std::size_t> chunkSpan(std::size_t count, int chunk, int chunks);

} // namespace frames
} // namespace vpi
