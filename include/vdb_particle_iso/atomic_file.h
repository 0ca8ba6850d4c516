// atomic_file.h — every output file is written under a temporary name and renamed.
//
// Contract:
//  - AtomicFile(path) picks the temporary name `dir/.vpi-PID-N.tmp` in the same directory as
//    @a path (N counts AtomicFile objects in this process), so the final rename(2) stays on one
//    filesystem and is atomic, and the temporary name is short whatever the length of @a path's
//    file name. The constructor touches nothing on disk.
//  - commit() renames the temporary file onto @a path (no fsync; a crash of the machine may
//    lose the file, a crash of the program cannot leave a half-written one). Until commit() the
//    old file at @a path, if any, is untouched. An existing file is replaced by a new inode with
//    the default permissions (umask), a symlink at @a path is replaced, not followed.
//  - The destructor removes the temporary file unless commit() succeeded; it never throws.
//  - removeTemporariesOnSignals() makes SIGINT, SIGTERM, SIGHUP, SIGPIPE and SIGXFSZ remove the
//    temporary files of every live AtomicFile before the signal's default action ends the
//    process (the signals whose disposition is not the default are left alone).
//  - AtomicFileSet writes several outputs all or nothing: add() writes each regular file into
//    its temporary file at once (so a full disk shows before anything is committed) and keeps
//    the bytes for devices and standard output in memory; commit() writes those, then renames
//    every temporary file. On any failure before the renames no output changes; the destructor
//    removes the temporary files of a set that was not committed.
//  - When @a path already exists and is neither a regular file nor a directory (a device such
//    as /dev/stdout or /dev/null, a FIFO), it is written directly: renaming would replace the
//    device node. Write errors are still reported.
//  - writeFileAtomically(path, writer) is an AtomicFileSet of one file.
//  - checkWritable(path) is meant to be called before a long computation: it throws when the
//    file could not be created later (directory missing, not a directory, not writable, path is
//    a directory, file name too long) by creating and removing the temporary file.
//
// Throws vpi::Error(Kind::IO) with a one-line message naming the path.
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace vpi {

class AtomicFile
{
public:
    /// @param path the final file name (relative or absolute).
    explicit AtomicFile(std::string path);
    ~AtomicFile();

    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::string& path() const { return mPath; }
    const std::string& tempPath() const { return mTempPath; }
    bool committed() const { return mCommitted; }

    /// Rename the temporary file onto path(). Throws Error(IO) when the rename fails
    /// (the temporary file is then removed by the destructor).
    void commit();

private:
    std::string mPath;
    std::string mTempPath;
    int mSlot = -1;   // entry in the list of temporary files removed on a signal
    bool mCommitted = false;
};

/// Install the signal handlers described above (idempotent; for commands, not libraries).
void removeTemporariesOnSignals();

/// Outputs of one run, committed together (see the contract above).
class AtomicFileSet
{
public:
    using Writer = std::function<void(std::ostream&)>;

    AtomicFileSet();
    ~AtomicFileSet();
    AtomicFileSet(const AtomicFileSet&) = delete;
    AtomicFileSet& operator=(const AtomicFileSet&) = delete;

    /// Run @a writer for @a path: into its temporary file, or into memory for a device.
    /// Throws Error(IO) naming @a path; an exception from @a writer propagates unchanged.
    void add(const std::string& path, const Writer& writer);
    /// Run @a writer into memory; commit() writes the bytes to standard output.
    void addStdout(const Writer& writer);
    /// Write the outputs kept in memory, then rename the temporary files onto their paths.
    void commit();

private:
    struct InMemory;
    std::vector<std::unique_ptr<AtomicFile>> mFiles;
    std::vector<InMemory> mInMemory;
};

/// Write @a path atomically: @a writer fills the stream (binary mode); on success the file
/// appears complete under @a path, on any failure nothing changes at @a path.
/// Throws Error(IO) naming @a path for open/write/close/rename failures.
void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer);

/// Throw Error(IO) naming @a path when a file could not be written there: its directory
/// does not exist, is not a directory or is not writable, @a path is a directory, or its file
/// name is longer than the filesystem allows.
/// Creates and removes a temporary file next to @a path; leaves an existing @a path untouched.
void checkWritable(const std::string& path);

} // namespace vpi
