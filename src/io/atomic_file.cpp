// atomic_file.cpp — temporary name + rename; see atomic_file.h.
#include "vdb_particle_iso/atomic_file.h"

#include "vdb_particle_iso/error.h"

#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace vpi {

namespace {

std::atomic<unsigned long> sTempCounter{0};

/// The temporary files a signal handler removes: fixed storage, so that the handler reads it
/// without allocating or locking (async-signal-safe).
struct TempSlot
{
    enum State : int { Free, Claimed, Live };
    std::atomic<int> state{Free};
    char path[PATH_MAX];
};
constexpr int kTempSlots = 64;
TempSlot sTempSlots[kTempSlots];

/// Enter @a path into a free slot. @return the slot, or -1 when none is free or the path is too
/// long (the file is then not removed on a signal).
int claimSlot(const std::string& path)
{
    if (path.size() >= PATH_MAX) return -1;
    for (int i = 0; i < kTempSlots; ++i) {
        int expected = TempSlot::Free;
        if (sTempSlots[i].state.compare_exchange_strong(expected, TempSlot::Claimed)) {
            std::memcpy(sTempSlots[i].path, path.c_str(), path.size() + 1);
            sTempSlots[i].state.store(TempSlot::Live);
            return i;
        }
    }
    return -1;
}

void releaseSlot(int& slot)
{
    if (slot >= 0) sTempSlots[slot].state.store(TempSlot::Free);
    slot = -1;
}

extern "C" void removeTemporariesAndDie(int sig)
{
    const int savedErrno = errno;
    for (TempSlot& s : sTempSlots) {
        if (s.state.load() == TempSlot::Live) ::unlink(s.path);
    }
    errno = savedErrno;
    // SA_RESETHAND restored the default action; the signal is delivered again on return.
    ::raise(sig);
}

/// Split @a path into directory prefix (with trailing '/', or empty) and file name.
void splitPath(const std::string& path, std::string& dir, std::string& name)
{
    const auto slash = path.find_last_of('/');
    if (slash == std::string::npos) {
        dir.clear();
        name = path;
    } else {
        dir = path.substr(0, slash + 1);
        name = path.substr(slash + 1);
    }
}

/// The directory of @a dir (a splitPath() prefix) as stat(2) takes it.
std::string directoryOf(const std::string& dir)
{
    std::string d = dir.empty() ? std::string(".") : dir;
    if (d.size() > 1 && d.back() == '/') d.pop_back();
    return d;
}

std::string errnoText(int err)
{
    return err != 0 ? std::string(std::strerror(err)) : std::string("I/O error");
}

[[noreturn]] void fail(const std::string& path, const std::string& why)
{
    throw Error(Error::Kind::IO, "cannot write '" + path + "': " + why);
}

/// Throw when @a path's file name is longer than its directory allows (the temporary file
/// would be created, the rename would fail).
void checkNameLength(const std::string& path)
{
    std::string dir, name;
    splitPath(path, dir, name);
    long limit = ::pathconf(directoryOf(dir).c_str(), _PC_NAME_MAX);
    if (limit <= 0) limit = NAME_MAX;
    if (name.size() > static_cast<std::size_t>(limit)) {
        fail(path, "file name too long (" + std::to_string(name.size()) + " bytes, the limit is "
             + std::to_string(limit) + ")");
    }
}

/// True when @a path exists and is a device or pipe, written in place.
bool isSpecialFile(const std::string& path)
{
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
}

/// Run @a writer into a string.
std::string render(const std::function<void(std::ostream&)>& writer)
{
    std::ostringstream os(std::ios::out | std::ios::binary);
    writer(os);
    return std::move(os).str();
}

/// Write all of @a bytes to @a fd; @return 0 or the errno of the failed write.
int writeAll(int fd, const std::string& bytes)
{
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            return errno;
        }
        done += std::size_t(n);
    }
    return 0;
}

/// Open @a target, run @a writer on it and check the stream after writing, flushing and
/// closing; failures name @a path (the file the user asked for).
void writeChecked(const std::string& path, const std::string& target,
                  const std::function<void(std::ostream&)>& writer)
{
    std::ofstream os;
    errno = 0;
    os.open(target, std::ios::out | std::ios::binary | std::ios::trunc);
    if (!os) fail(path, "cannot create '" + target + "': " + errnoText(errno));
    errno = 0;
    writer(os);
    if (!os) fail(path, "write failed: " + errnoText(errno));
    os.flush();
    if (!os) fail(path, "write failed: " + errnoText(errno));
    os.close();
    if (os.fail()) fail(path, "close failed: " + errnoText(errno));
}

} // namespace

AtomicFile::AtomicFile(std::string path) : mPath(std::move(path))
{
    std::string dir, name;
    splitPath(mPath, dir, name);
    mTempPath = dir + ".vpi-" + std::to_string(static_cast<long>(::getpid())) + "-"
        + std::to_string(sTempCounter.fetch_add(1)) + ".tmp";
    mSlot = claimSlot(mTempPath);
}

AtomicFile::~AtomicFile()
{
    if (!mCommitted) ::unlink(mTempPath.c_str());   // ENOENT is fine: nothing was created
    releaseSlot(mSlot);
}

void AtomicFile::commit()
{
    if (mCommitted) return;
    if (::rename(mTempPath.c_str(), mPath.c_str()) != 0) {
        fail(mPath, "rename from '" + mTempPath + "' failed: " + errnoText(errno));
    }
    mCommitted = true;
    releaseSlot(mSlot);
}

void removeTemporariesOnSignals()
{
    for (const int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGXFSZ}) {
        struct sigaction old;
        if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
        struct sigaction sa;
        std::memset(&sa, 0, sizeof(sa));
        sa.sa_handler = removeTemporariesAndDie;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_RESETHAND;
        ::sigaction(sig, &sa, nullptr);
    }
}

struct AtomicFileSet::InMemory
{
    std::string path;   // empty: standard output
    std::string bytes;
};

AtomicFileSet::AtomicFileSet() = default;
AtomicFileSet::~AtomicFileSet() = default;

void AtomicFileSet::add(const std::string& path, const Writer& writer)
{
    if (path.empty()) fail(path, "empty file name");
    if (isSpecialFile(path)) {
        // A device or pipe (/dev/null, a FIFO): written in place at commit(); renaming would
        // replace it.
        mInMemory.push_back({path, render(writer)});
        return;
    }
    checkNameLength(path);
    mFiles.push_back(std::make_unique<AtomicFile>(path));
    writeChecked(path, mFiles.back()->tempPath(), writer);
}

void AtomicFileSet::addStdout(const Writer& writer)
{
    mInMemory.push_back({std::string(), render(writer)});
}

void AtomicFileSet::commit()
{
    for (const InMemory& m : mInMemory) {
        if (m.path.empty()) {
            if (const int err = writeAll(STDOUT_FILENO, m.bytes)) {
                throw Error(Error::Kind::IO, "cannot write to standard output: " + errnoText(err));
            }
            continue;
        }
        const int fd = ::open(m.path.c_str(), O_WRONLY | O_CLOEXEC);
        if (fd < 0) fail(m.path, errnoText(errno));
        const int err = writeAll(fd, m.bytes);
        if (::close(fd) != 0 && err == 0) fail(m.path, "close failed: " + errnoText(errno));
        if (err != 0) fail(m.path, "write failed: " + errnoText(err));
    }
    for (const auto& f : mFiles) f->commit();
}

void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer)
{
    AtomicFileSet set;
    set.add(path, writer);
    set.commit();
}

void checkWritable(const std::string& path)
{
    if (path.empty()) fail(path, "empty file name");
    std::string dir, name;
    splitPath(path, dir, name);
    if (name.empty()) fail(path, "names a directory, not a file");

    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) fail(path, "is a directory");
        if (!S_ISREG(st.st_mode)) {   // device or pipe: written in place (AtomicFileSet)
            if (::access(path.c_str(), W_OK) != 0) fail(path, errnoText(errno));
            return;
        }
    }

    const std::string dirForStat = directoryOf(dir);
    if (::stat(dirForStat.c_str(), &st) != 0) {
        const int err = errno;
        if (err == ENOENT) fail(path, "directory '" + dirForStat + "' does not exist");
        if (err == ENOTDIR) fail(path, "'" + dirForStat + "' is not a directory");
        fail(path, "cannot access directory '" + dirForStat + "': " + errnoText(err));
    }
    if (!S_ISDIR(st.st_mode)) fail(path, "'" + dirForStat + "' is not a directory");
    checkNameLength(path);

    AtomicFile probe(path);
    const int fd = ::open(probe.tempPath().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        const int err = errno;
        if (err == ENAMETOOLONG) fail(path, "file name too long");
        fail(path, "directory '" + dirForStat + "' is not writable: " + errnoText(err));
    }
    ::close(fd);
    // ~AtomicFile removes the probe file.
}

} // namespace vpi
