#pragma once
// Small helpers shared by the experiment and failover runners (process spawning, files).
#include <string>
#include <vector>

namespace harrier::tools {

/// Directory of the running executable (the build's bin/).
std::string SelfDir();
/// Splits one CSV line (no quoting in Harrier's traces).
std::vector<std::string> SplitCsv(const std::string& line);
/// Writes `text` to `path`; throws std::runtime_error when it cannot.
void WriteFile(const std::string& path, const std::string& text);
/// printf-style formatting of one number.
std::string Fmt(const char* format, double value);
/// Runs argv[0] with stdout and stderr to `log_path`, waits; the exit code (128 + signal
/// when killed).
int RunAndWait(const std::vector<std::string>& argv, const std::string& log_path);
/// mkdir -p; throws std::runtime_error when it cannot.
void MakeDirs(const std::string& path);
/// A JSON number, or null when not finite.
std::string JsonNumber(double value);
/// Reads one numeric field "key": value from a flat JSON text (the launcher's summary).
double JsonField(const std::string& json, const std::string& key, double fallback);

}  // namespace harrier::tools
