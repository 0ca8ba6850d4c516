// error.h — the one exception type the library throws.
//
// Every failure a caller can cause (a bad file or grid, a setting out of range, an unwritable
// output) is reported as vpi::Error with a one-line message that names the file, the grid or
// the setting ("ParticleSettings::scale must be a positive number, not -1"). The library never
// calls exit(); the command maps the kinds to its exit statuses and the settings to its options.
#pragma once

#include <stdexcept>
#include <string>

namespace vpi {

class Error : public std::runtime_error
{
public:
    enum class Kind {
        InvalidInput,   ///< the input file or grid cannot be used
        InvalidSetting, ///< a setting has a nonsense value
        IO,             ///< a file cannot be read or written
        Cancelled,      ///< the caller asked to stop (Progress, interrupter)
        Internal,       ///< a bug: an invariant of the library does not hold
    };

    Error(Kind kind, const std::string& message) : std::runtime_error(message), mKind(kind) {}

    Kind kind() const { return mKind; }

private:
    Kind mKind;
};

} // namespace vpi
