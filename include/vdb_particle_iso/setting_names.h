// setting_names.h — the library's setting names in a message, said the caller's way.
//
// A vpi::Error message names a setting as the library knows it ("ParticleSettings::scale must
// be a positive number, not -1"); the command says "--scale", the Python module "scale".
#pragma once

#include <initializer_list>
#include <string>
#include <utility>

namespace vpi {

/// @a message with every occurrence of each pair's first string replaced by its second.
inline std::string renameSettings(std::string message,
                                  std::initializer_list<std::pair<const char*, const char*>> names)
{
    for (const auto& [setting, name] : names) {
        const std::string from(setting), to(name);
        for (std::size_t at = message.find(from); at != std::string::npos;
             at = message.find(from, at + to.size()))
            message.replace(at, from.size(), to);
    }
    return message;
}

} // namespace vpi
