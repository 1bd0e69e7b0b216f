// Shared plumbing for facerig commands: exit codes, the one-line error format of
// PIPELINE.md, --quiet/--verbose.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace facerig {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // bad input or failure
constexpr int kExitUsage = 2;    // bad usage

/// Parses argv with `app` (whose options were added by the caller), then calls `run`.
/// Maps CLI11 errors to exit 2, facerig/std exceptions to exit 1 with the line
/// "facerig <command>: error: <message>" on stderr.
int RunCommand(const std::string& command, CLI::App& app, int argc, char** argv,
               const std::function<void()>& run);

/// Adds --quiet and --verbose to `app`; they take effect when RunCommand parses.
void AddVerbosityFlags(CLI::App& app);

/// Parses --units (mm|cm|m|dm) to the factor that converts to millimetres.
double UnitsToMillimetres(const std::string& units);

}  // namespace facerig
