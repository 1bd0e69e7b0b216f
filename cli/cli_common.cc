#include "cli/cli_common.h"

#include <cstdio>
#include <exception>
#include <new>

#include "core/errors.h"
#include "core/progress.h"

namespace facerig {
namespace {
bool g_quiet = false;
bool g_verbose = false;
}  // namespace

void AddVerbosityFlags(CLI::App& app) {
  app.add_flag("-q,--quiet", g_quiet, "Print nothing but errors");
  app.add_flag("-v,--verbose", g_verbose, "Print more detail");
}

int RunCommand(const std::string& command, CLI::App& app, int argc, char** argv,
               const std::function<void()>& run) {
  g_quiet = g_verbose = false;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "facerig %s: error: %s; see 'facerig %s --help'\n", command.c_str(),
                 e.what(), command.c_str());
    return kExitUsage;
  }
  SetVerbosity(g_quiet ? Verbosity::kQuiet : g_verbose ? Verbosity::kVerbose : Verbosity::kNormal);
  try {
    run();
  } catch (const Error& e) {
    std::fprintf(stderr, "facerig %s: error: %s\n", command.c_str(), e.what());
    return kExitFailure;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "facerig %s: error: out of memory; try a smaller input\n",
                 command.c_str());
    return kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "facerig %s: error: %s\n", command.c_str(), e.what());
    return kExitFailure;
  }
  return kExitOk;
}

double UnitsToMillimetres(const std::string& units) {
  if (units == "mm") return 1.0;
  if (units == "cm") return 10.0;
  if (units == "dm") return 100.0;
  if (units == "m") return 1000.0;
  throw InvalidInput("unknown units '" + units + "', --units; use mm, cm, dm or m");
}

}  // namespace facerig
