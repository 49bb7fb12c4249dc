// Shared main() wrapper for the volmem CLIs: the library throws volmem::Error, the CLI prints one
// line "error: <file>: <place>: <problem>" and exits with its category's status (status.h, README
// "Exit status"): 2 bad input, 4 I/O failure, 3 internal (printed "internal error: ..."). CLI11 parse
// errors exit 2 with an error line that names the unknown option or subcommand and the closest valid
// one (explain_parse_error); every tool answers --version. Out of memory exits 3 ("error: out of memory"), as does anything else unexpected
// ("internal error: ..."), so it is never mistaken for success or for bad input.
#pragma once
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include "did_you_mean.h"
#include "status.h"

namespace volmem {

// The tool's name as typed, without its directory ("replay" for build/bin/replay).
inline std::string program_name(int argc, char** argv) {
  if (argc < 1 || !argv[0]) return "volmem";
  const std::string path = argv[0];
  return path.substr(path.find_last_of('/') + 1);
}

// CLI11's own parse messages ("--config is required" for a mistyped --confg, "A subcommand is
// required" for a mistyped subcommand) hide the actual mistake. This re-reads the command line
// against the app's tree and names the first unknown subcommand or option, with the closest valid
// one; otherwise it restates CLI11's message in the tools' "<place>: <problem>" form.
inline std::string explain_parse_error(const CLI::App& app, int argc, char** argv, const CLI::ParseError& e) {
  const CLI::App* cur = &app;
  std::string command = program_name(argc, argv);
  auto subcommand_names = [](const CLI::App* a) {
    std::vector<std::string> names;
    for (const CLI::App* s : a->get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
    return names;
  };
  auto find_option = [](const CLI::App* a, const std::string& name) -> const CLI::Option* {
    for (const CLI::Option* o : a->get_options())
      for (const std::string& l : o->get_lnames())
        if ("--" + l == name) return o;
    return nullptr;
  };
  auto option_names = [](const CLI::App* a) {
    std::vector<std::string> names;
    for (const CLI::Option* o : a->get_options())
      for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    return names;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string tok = argv[i];
    if (tok == "--") break;
    if (tok.rfind("--", 0) == 0) {
      const std::string name = tok.substr(0, tok.find('='));
      const CLI::Option* o = find_option(cur, name);
      if (!o) {
        const std::vector<std::string> valid = option_names(cur);
        return name + ": unknown option of '" + command + "'" + did_you_mean(name, valid) +
               " (see '" + command + " --help')";
      }
      if (tok.find('=') == std::string::npos && o->get_items_expected_max() > 0)
        for (int taken = 0; taken < o->get_items_expected_max() && i + 1 < argc && argv[i + 1][0] != '-'; ++taken) ++i;
      continue;
    }
    if (tok.size() > 1 && tok[0] == '-') continue;  // short flags: CLI11's message names them
    const std::vector<std::string> subs = subcommand_names(cur);
    if (subs.empty()) continue;  // a positional argument
    const CLI::App* next = nullptr;
    for (const CLI::App* s : cur->get_subcommands([](const CLI::App*) { return true; }))
      if (s->get_name() == tok) next = s;
    if (!next)
      return tok + ": unknown subcommand of '" + command + "'" + did_you_mean(tok, subs) + " (valid: " +
             join_words(subs) + ")";
    cur = next;
    command += " " + tok;
  }
  const std::vector<std::string> subs = subcommand_names(cur);
  if (dynamic_cast<const CLI::RequiredError*>(&e) && !subs.empty() && cur->get_subcommands().empty())
    return command + ": a subcommand is required (valid: " + join_words(subs) + ")";
  std::string what = e.what();
  if (const size_t req = what.find(" is required"); req != std::string::npos && what.rfind("--", 0) == 0)
    return what.substr(0, req) + ": required, not given" + " (see '" + command + " --help')";
  // CLI11's counting phrases, in words ("--trace: At Most 1 required but received 2").
  if (size_t at = what.find(": At Most "); at != std::string::npos) {
    const size_t but = what.find(" required but received ", at);
    if (but != std::string::npos)
      what = what.substr(0, at) + ": takes at most " + what.substr(at + 10, but - at - 10) + " value(s), given " +
             what.substr(but + 23);
  }
  if (size_t req = what.find(" required "); req != std::string::npos && what.size() > 8 &&
                                             what.compare(what.size() - 8, 8, " missing") == 0) {
    const size_t colon = what.rfind(": ", req);
    if (colon != std::string::npos)
      what = what.substr(0, colon) + ": needs a value (" + what.substr(req + 10, what.size() - 8 - req - 10) + ")";
  }
  return command + ": " + what + " (see '" + command + " --help')";
}

template <class Body>
int run_cli(CLI::App& app, int argc, char** argv, Body&& body) {
  try {
    try {
      app.set_version_flag("--version", program_name(argc, argv) + " (volmem) " + VOLMEM_VERSION);
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      std::fprintf(stderr, "error: %s\n", explain_parse_error(app, argc, argv, e).c_str());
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
