// cli_common.h — what the project's commands share: parsing with one-line errors, and the
// mapping of library exceptions to one line on stderr and an exit status.
#pragma once

#include "vdb_particle_iso/error.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <initializer_list>
#include <string>

namespace vpi {
namespace cli {

/// Parse the command line. @return -1 to go on, otherwise the exit status to return at once
/// (0 after --help or --version, 2 after a one-line usage error on stderr).
inline int parse(CLI::App& app, int argc, char** argv, const char* name)
{
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "%s: error: %s (see --help)\n", name, e.what());
        return 2;
    }
    return -1;
}

/// Run @a body, turning every exception into one line on stderr and an exit status
/// (vpi::Error::exitCode(), or 5 for anything unexpected).
template<typename Body>
int guarded(const char* name, Body&& body)
{
    try {
        return body();
    } catch (const vpi::Error& e) {
        std::fprintf(stderr, "%s: error: %s\n", name, e.what());
        return e.exitCode();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: internal error: %s\n", name, e.what());
        return 5;
    }
}

/// True when @a path ends in @a extension (".vdb", ".png").
inline bool hasExtension(const std::string& path, const std::string& extension)
{
    return path.size() > extension.size() &&
           path.compare(path.size() - extension.size(), extension.size(), extension) == 0;
}

/// An output option whose file must have a given extension (empty file: option not given).
struct TypedOutput
{
    const char* option;
    const std::string& file;
    const char* extension;
};

/// Checks every typed output; prints "NAME: error: OPTION 'FILE': must be a EXT file" for the
/// first one that does not match. @return 2 (the usage exit status) on a mismatch, else -1.
inline int checkExtensions(const char* name, std::initializer_list<TypedOutput> outputs)
{
    for (const TypedOutput& t : outputs) {
        if (!t.file.empty() && !hasExtension(t.file, t.extension)) {
            std::fprintf(stderr, "%s: error: %s '%s': must be a %s file\n", name, t.option,
                         t.file.c_str(), t.extension);
            return 2;
        }
    }
    return -1;
}

} // namespace cli
} // namespace vpi
