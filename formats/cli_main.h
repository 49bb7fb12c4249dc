// Shared main() wrapper for the volmem CLIs: the library throws volmem::Error, the CLI prints one
// line "error: <file>: <place>: <problem>" and exits with its category's status (status.h, README
// "Exit status"): 2 bad input, 4 I/O failure, 3 internal (printed "internal error: ..."). CLI11 parse
// errors exit 2. Out of memory exits 3 ("error: out of memory"), as does anything else unexpected
// ("internal error: ..."), so it is never mistaken for success or for bad input.
#pragma once
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <new>

#include "status.h"

namespace volmem {

template <class Body>
int run_cli(CLI::App& app, int argc, char** argv, Body&& body) {
  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      app.exit(e);
      return kExitBadInput;
    }
    return body();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: %s\n", e.kind() == ErrorKind::kInternal ? "internal error" : "error", e.what());
    return exit_status(e.kind());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of memory\n");
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return kExitInternal;
  }
}

}  // namespace volmem
