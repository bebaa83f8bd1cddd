// What every `motiondb` subcommand shares: the command table entry, exit codes, the progress bar
// and the Error -> message mapping. Each command folder (importers/, inspect/, indexer/, query/,
// eval/) implements its commands as `int run_xxx(const std::vector<std::string>& args)` (args
// exclude the program and subcommand names) and registers them in cli/main.cc.
#ifndef MOTIONDB_CLI_COMMAND_H_
#define MOTIONDB_CLI_COMMAND_H_

#include <boost/program_options.hpp>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/motion.h"

namespace motiondb::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // bad input or a failed operation
constexpr int kExitUsage = 2;    // wrong command line

struct Command {
  std::string name;
  std::string summary;
  std::function<int(const std::vector<std::string>&)> run;
};

// Parses args against options (and positional, if given) into vm. On --help prints usage, the
// options and `epilogue` (to stdout) and returns kExitOk in *exit_code; on a usage error prints
// the message and usage to stderr and returns kExitUsage. Returns true when the command should go
// on.
bool parse_command_line(const std::vector<std::string>& args, const std::string& usage,
                        const boost::program_options::options_description& options,
                        const boost::program_options::positional_options_description* positional,
                        boost::program_options::variables_map* vm, int* exit_code,
                        const std::string& epilogue = "");

// Prints "motiondb: <message>", a blank line, the usage and the options to stderr; returns
// kExitUsage.
int usage_error(const std::string& message, const std::string& usage,
                const boost::program_options::options_description& options);
// Prints "motiondb: <message>" to stderr; returns kExitUsage.
int usage_error(const std::string& message);

// True when the option was given on the command line (not just filled in by its default).
bool given(const boost::program_options::variables_map& vm, const char* name);

// Prints "motiondb: <where: what>" to stderr and returns kExitFailure.
int report(const Error& error);

// The non-empty items of a comma-separated list ("a,,b" -> {"a", "b"}).
std::vector<std::string> split_list(const std::string& text);

// The finite numbers of a comma-separated list; kInvalidInput naming `flag` for an item that is
// not one, or for an empty list.
Result<std::vector<double>> parse_number_list(const std::string& text, const std::string& flag);
// "1e-06,0.001,0.1": what parse_number_list reads back, each number as shortest_number spells it.
std::string number_list_text(const std::vector<double>& values);

// The shortest decimal text that reads back as `value`: 0.005, 2e-05, 0.7.
std::string shortest_number(double value);
// `text` in lines of at most 80 columns, the first starting with `first` and the others indented
// by first.size() spaces, words kept whole; ends with a newline.
std::string wrap_text(const std::string& first, const std::string& text);

// `title`, then the key=value items of `settings` (separated by ';', as ModelSpec::to_string and
// SynthesisOptions::to_string write them) in lines of at most 80 columns, every number and
// number list in shortest_number's form: the --help section that lists --set or --synthesis keys.
std::string settings_help(const std::string& title, const std::string& settings);

// A double option defaulting to *target whose --help shows that default as shortest_number does
// (program_options itself prints 17 significant digits: 0.69999999999999996).
boost::program_options::typed_value<double>* number_value(double* target);

// A take from a file: the AMC file at `path` on the ASF `skeleton` when one is given, else the
// BVH file at `path`. Errors name the file (and line) as the readers do.
Result<Motion> read_motion_file(const std::string& path, const std::string& skeleton);

// A one-line progress bar on stderr, drawn only when stderr is a terminal.
class Progress {
 public:
  Progress(std::string label, std::size_t total);
  ~Progress();
  void update(std::size_t done, const std::string& item = "");
  // Erases the bar (the next update draws it again): call before printing to the terminal.
  void clear();
  void finish();

 private:
  std::string label_;
  std::size_t total_;
  bool enabled_;
  bool finished_ = false;
};

}  // namespace motiondb::cli

#endif  // MOTIONDB_CLI_COMMAND_H_
