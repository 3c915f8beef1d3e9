#include "soi/common/config/yaml.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace soi::config {

struct Node::State {
  std::string file;
  YAML::Node root;
  LoadLimits limits;
  std::vector<std::string> errors;
  std::size_t dropped = 0;
  std::map<std::string, Location> visited;

  Location LocationOf(const YAML::Node& n) const {
    Location loc{file, 0, 0};
    if (n.IsDefined()) {
      const YAML::Mark m = n.Mark();
      if (m.line >= 0) {
        loc.line = m.line + 1;
        loc.column = m.column + 1;
      }
    }
    return loc;
  }
  void Add(std::string message) {
    if (errors.size() < limits.max_errors) {
      errors.push_back(std::move(message));
    } else {
      ++dropped;
    }
  }
};

namespace {

std::string Quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (char c : s.substr(0, kMax)) {
    out += std::isprint(static_cast<unsigned char>(c))
               ? std::string(1, c)
               : fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

std::string FormatNumber(double x) {
  return fmt::format("{}", x);
}

// Nesting depth of the text before parsing (see LoadLimits). Counts flow brackets outside
// quoted scalars and comments, and the block indentation of each line (spaces and the
// "- " / "? " / ": " indicators in front of its content). Over-counting only costs a
// legitimate file its nesting headroom; yaml-cpp's own recursion limit backs this up.
Status CheckNesting(std::string_view text, const std::string& name, const LoadLimits& limits) {
  int flow = 0;
  int line = 1;
  char quote = 0;
  bool line_start = true;
  int indent = 0;
  char prev = '\n';
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = true;
      indent = 0;
      prev = c;
      continue;
    }
    if (quote) {
      if (quote == '"' && c == '\\') {
        ++i;  // skip the escaped character
      } else if (c == quote) {
        if (quote == '\'' && i + 1 < text.size() && text[i + 1] == '\'') {
          ++i;
        } else {
          quote = 0;
        }
      }
      prev = c;
      continue;
    }
    if (line_start) {
      const bool indicator = (c == '-' || c == '?' || c == ':') &&
                             (i + 1 >= text.size() || text[i + 1] == ' ' || text[i + 1] == '\n');
      if (c == ' ' || c == '\t' || indicator) {
        if (++indent > limits.max_indent_columns) {
          return ParseError(fmt::format("{}:{}: nesting deeper than {} columns of indentation",
                                        name, line, limits.max_indent_columns));
        }
        prev = c;
        continue;
      }
      line_start = false;
    }
    const bool token_start = prev == ' ' || prev == '\t' || prev == '\n' || prev == '[' ||
                             prev == '{' || prev == ',' || prev == ':' || prev == '-' ||
                             prev == '?';
    if (c == '#' && (prev == ' ' || prev == '\t' || prev == '\n')) {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i;
    } else if ((c == '\'' || c == '"') && token_start) {
      quote = c;
    } else if (c == '[' || c == '{') {
      if (++flow > limits.max_flow_depth) {
        return ParseError(fmt::format("{}:{}: brackets nested deeper than {} levels", name, line,
                                      limits.max_flow_depth));
      }
    } else if ((c == ']' || c == '}') && flow > 0) {
      --flow;
    }
    prev = c;
  }
  return Status::Ok();
}

}  // namespace

std::string Location::ToString() const {
  if (line <= 0) return file;
  return fmt::format("{}:{}:{}", file, line, column);
}

bool NumberSpec::Accepts(double x) const {
  if (!std::isfinite(x)) return false;
  if (min && (min_exclusive ? !(x > *min) : !(x >= *min))) return false;
  if (max && (max_exclusive ? !(x < *max) : !(x <= *max))) return false;
  return true;
}

std::string NumberSpec::Describe() const {
  std::string s = "a number";
  if (!unit.empty()) s += " in " + unit;
  if (min && max) {
    s += fmt::format(" in {}{}, {}{}", min_exclusive ? "(" : "[", FormatNumber(*min),
                     FormatNumber(*max), max_exclusive ? ")" : "]");
  } else if (min) {
    s += fmt::format(" {} {}", min_exclusive ? ">" : ">=", FormatNumber(*min));
  } else if (max) {
    s += fmt::format(" {} {}", max_exclusive ? "<" : "<=", FormatNumber(*max));
  }
  return s;
}

std::size_t EditDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

std::string NearestWord(std::string_view word, std::span<const std::string_view> candidates) {
  if (word.size() > 64) return {};  // keeps the quadratic distance cheap on hostile input
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const auto c : candidates) {
    const std::size_t d = EditDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = std::string(c);
    }
  }
  return best;
}

// ---------------------------------------------------------------- Node

Node& Node::operator=(const Node& other) {
  if (this != &other) {
    node_.reset(other.node_);
    path_ = other.path_;
    state_ = other.state_;
  }
  return *this;
}

Node& Node::operator=(Node&& other) noexcept {
  if (this != &other) {
    node_.reset(other.node_);
    path_ = std::move(other.path_);
    state_ = other.state_;
  }
  return *this;
}

Location Node::location() const {
  if (!state_) return {};
  return state_->LocationOf(node_);
}

std::string Node::Describe() const {
  switch (node_.Type()) {
    case YAML::NodeType::Undefined: return "nothing";
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Scalar: return Quote(node_.Scalar());
    case YAML::NodeType::Sequence: return fmt::format("a sequence of {}", node_.size());
    case YAML::NodeType::Map: return "a map";
  }
  return "?";
}

void Node::Error(const std::string& message) const {
  if (!state_) return;
  state_->Add(fmt::format("{}: {}: {}", location().ToString(),
                          path_.empty() ? "(top level)" : path_, message));
}

void Node::ErrorExpected(const std::string& what) const {
  Error(fmt::format("expected {}, got {}", what, Describe()));
}

std::string Node::ChildPath(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool Node::ExpectMap(std::initializer_list<std::string_view> allowed) const {
  return ExpectMap(std::span<const std::string_view>(allowed.begin(), allowed.size()));
}

bool Node::ExpectMap(std::span<const std::string_view> allowed) const {
  if (!node_.IsMap()) {
    ErrorExpected("a map");
    return false;
  }
  std::set<std::string> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const Node key(it->first, path_, state_);
    if (!it->first.IsScalar()) {
      key.Error("map keys must be plain names, got " + key.Describe());
      continue;
    }
    const std::string& name = it->first.Scalar();
    const Node field(it->first, ChildPath(name), state_);
    if (!seen.insert(name).second) {
      field.Error("duplicate key '" + name + "'");
      continue;
    }
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      const std::string near = NearestWord(name, allowed);
      std::string msg = "unknown key '" + name + "'";
      if (!near.empty()) {
        msg += " (did you mean '" + near + "'?)";
      } else if (allowed.size() <= 12) {
        std::vector<std::string_view> sorted(allowed.begin(), allowed.end());
        std::sort(sorted.begin(), sorted.end());
        msg += "; allowed keys: ";
        for (std::size_t i = 0; i < sorted.size(); ++i) {
          msg += (i ? ", " : "") + std::string(sorted[i]);
        }
      }
      field.Error(msg);
    }
  }
  return true;
}

bool Node::Has(std::string_view key) const {
  const Node c = (*this)[key];
  return c.defined() && !c.IsNull();
}

Node Node::operator[](std::string_view key) const {
  const std::string path = ChildPath(key);
  if (!node_.IsMap()) return Node(YAML::Node(YAML::NodeType::Undefined), path, state_);
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) {
      Node child(it->second, path, state_);
      if (state_) {
        // A null value has no mark of its own; point at its key instead.
        state_->visited[path] =
            it->second.IsNull() ? state_->LocationOf(it->first) : child.location();
      }
      return child;
    }
  }
  return Node(YAML::Node(YAML::NodeType::Undefined), path, state_);
}

std::vector<std::pair<std::string, Node>> Node::Entries() const {
  std::vector<std::pair<std::string, Node>> out;
  if (!node_.IsMap()) return out;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) continue;
    const std::string path = ChildPath(it->first.Scalar());
    Node child(it->second, path, state_);
    if (state_) state_->visited[path] = child.location();
    out.emplace_back(it->first.Scalar(), std::move(child));
  }
  return out;
}

std::vector<Node> Node::Elements(std::size_t min_size, std::size_t max_size) const {
  if (!node_.IsSequence()) {
    ErrorExpected("a sequence");
    return {};
  }
  const std::size_t n = node_.size();
  if (n < min_size || (max_size > 0 && n > max_size)) {
    if (max_size == min_size) {
      ErrorExpected(fmt::format("a sequence of {}", min_size));
    } else if (max_size == 0) {
      ErrorExpected(fmt::format("a sequence of at least {}", min_size));
    } else {
      ErrorExpected(fmt::format("a sequence of {} to {}", min_size, max_size));
    }
    return {};
  }
  std::vector<Node> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string path = fmt::format("{}[{}]", path_, i);
    Node child(node_[i], path, state_);
    if (state_) state_->visited[path] = child.location();
    out.push_back(std::move(child));
  }
  return out;
}

double Node::AsNumber(const NumberSpec& spec, double fallback) const {
  if (!node_.IsScalar()) {
    ErrorExpected(spec.Describe());
    return fallback;
  }
  const std::string& s = node_.Scalar();
  double x = 0;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, x);
  if (ec != std::errc() || ptr != end || !std::isfinite(x) || !spec.Accepts(x)) {
    ErrorExpected(spec.Describe());
    return fallback;
  }
  return x;
}

std::int64_t Node::AsInteger(std::int64_t min, std::int64_t max, std::int64_t fallback) const {
  const std::string what = fmt::format("an integer in [{}, {}]", min, max);
  if (!node_.IsScalar()) {
    ErrorExpected(what);
    return fallback;
  }
  const std::string& s = node_.Scalar();
  std::int64_t x = 0;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, x);
  if (ec != std::errc() || ptr != end || x < min || x > max) {
    ErrorExpected(what);
    return fallback;
  }
  return x;
}

std::string Node::AsString(bool allow_empty) const {
  if (!node_.IsScalar() || (!allow_empty && node_.Scalar().empty())) {
    ErrorExpected(allow_empty ? "a string" : "a non-empty string");
    return {};
  }
  return node_.Scalar();
}

bool Node::AsBool(bool fallback) const {
  if (node_.IsScalar()) {
    std::string s = node_.Scalar();
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (s == "true" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "no" || s == "off") return false;
  }
  ErrorExpected("true or false");
  return fallback;
}

std::string Node::JoinNames(std::span<const std::string_view> names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i];
  }
  return out;
}

std::size_t Node::AsEnumIndex(std::span<const std::string_view> names, std::size_t fallback) const {
  if (node_.IsScalar()) {
    const std::string& s = node_.Scalar();
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (s == names[i]) return i;
    }
    std::string msg = "expected one of " + JoinNames(names) + ", got " + Describe();
    const std::string near = NearestWord(s, names);
    if (!near.empty()) msg += " (did you mean '" + near + "'?)";
    Error(msg);
    return fallback;
  }
  ErrorExpected("one of " + JoinNames(names));
  return fallback;
}

std::vector<double> Node::AsNumbers(const NumberSpec& spec, std::size_t count) const {
  const std::string what =
      count > 0 ? fmt::format("a sequence of {} numbers", count) : "a sequence of numbers";
  if (!node_.IsSequence() || (count > 0 && node_.size() != count)) {
    ErrorExpected(what);
    return std::vector<double>(count, 0.0);
  }
  std::vector<double> out;
  for (const Node& e : Elements()) out.push_back(e.AsNumber(spec));
  return out;
}

Node Node::Required(std::string_view key, std::string_view what) const {
  Node child = (*this)[key];
  if (child.defined() && !child.IsNull()) return child;
  if (!state_ || !node_.IsMap()) return child;  // a non-map was reported by whoever expected it
  const auto it = state_->visited.find(child.path());
  if (child.defined() && it != state_->visited.end() && it->second.line > 0) {
    // "key:" with nothing after it: point at the key.
    state_->Add(fmt::format("{}: {}: missing required value (expected {})", it->second.ToString(),
                            child.path(), what));
  } else {
    // Reported at the enclosing map, which is where the field should have been.
    state_->Add(fmt::format("{}: {}: missing required field (expected {})", location().ToString(),
                            child.path(), what));
  }
  return Node(YAML::Node(YAML::NodeType::Undefined), child.path(), state_);
}

double Node::Number(std::string_view key, const NumberSpec& spec) const {
  const Node c = Required(key, spec.Describe());
  return c.defined() ? c.AsNumber(spec) : 0.0;
}
double Node::Number(std::string_view key, const NumberSpec& spec, double default_value) const {
  const Node c = (*this)[key];
  if (!c.defined() || c.IsNull()) return default_value;
  return c.AsNumber(spec, default_value);
}
std::int64_t Node::Integer(std::string_view key, std::int64_t min, std::int64_t max) const {
  const Node c = Required(key, fmt::format("an integer in [{}, {}]", min, max));
  return c.defined() ? c.AsInteger(min, max, min) : min;
}
std::int64_t Node::Integer(std::string_view key, std::int64_t min, std::int64_t max,
                           std::int64_t default_value) const {
  const Node c = (*this)[key];
  if (!c.defined() || c.IsNull()) return default_value;
  return c.AsInteger(min, max, default_value);
}
std::string Node::String(std::string_view key) const {
  const Node c = Required(key, "a non-empty string");
  return c.defined() ? c.AsString() : std::string();
}
std::string Node::String(std::string_view key, std::string default_value) const {
  const Node c = (*this)[key];
  if (!c.defined() || c.IsNull()) return default_value;
  return c.AsString(true);
}
bool Node::Bool(std::string_view key, bool default_value) const {
  const Node c = (*this)[key];
  if (!c.defined() || c.IsNull()) return default_value;
  return c.AsBool(default_value);
}
std::vector<double> Node::Numbers(std::string_view key, const NumberSpec& spec,
                                  std::size_t count) const {
  const Node c = Required(key, count > 0 ? fmt::format("a sequence of {} numbers", count)
                                         : std::string("a sequence of numbers"));
  return c.defined() ? c.AsNumbers(spec, count) : std::vector<double>(count, 0.0);
}
std::vector<double> Node::Numbers(std::string_view key, const NumberSpec& spec, std::size_t count,
                                  std::vector<double> default_value) const {
  const Node c = (*this)[key];
  if (!c.defined() || c.IsNull()) return default_value;
  return c.AsNumbers(spec, count);
}

// ---------------------------------------------------------------- Document

Result<Document> Document::LoadString(std::string_view text, std::string name,
                                      const LoadLimits& limits) {
  if (text.size() > limits.max_bytes) {
    return ParseError(fmt::format("{}: {} bytes is more than the {} a YAML file may have", name,
                                  text.size(), limits.max_bytes));
  }
  if (text.find('\0') != std::string_view::npos) {
    return ParseError(
        fmt::format("{}: byte {}: NUL character in a YAML text file", name, text.find('\0')));
  }
  SOI_RETURN_IF_ERROR(CheckNesting(text, name, limits));
  auto state = std::make_shared<Node::State>();
  state->file = std::move(name);
  state->limits = limits;
  try {
    state->root = YAML::Load(std::string(text));
  } catch (const YAML::ParserException& e) {
    return ParseError(fmt::format("{}:{}:{}: YAML syntax error: {}", state->file, e.mark.line + 1,
                                  e.mark.column + 1, e.msg));
  } catch (const YAML::Exception& e) {
    return ParseError(fmt::format("{}: YAML error: {}", state->file, e.what()));
  }
  return Document(std::move(state));
}

Result<Document> Document::LoadFile(const std::filesystem::path& path, const LoadLimits& limits) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) {
    return ec == std::errc::no_such_file_or_directory
               ? NotFound(path.string() + ": no such file")
               : IoError(path.string() + ": " + ec.message());
  }
  if (size > limits.max_bytes) {
    return ParseError(fmt::format("{}: {} bytes is more than the {} a YAML file may have",
                                  path.string(), size, limits.max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path.string() + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return LoadString(buffer.str(), path.string(), limits);
}

Node Document::root() const {
  return Node(state_->root, "", state_.get());
}
const std::string& Document::file() const {
  return state_->file;
}
bool Document::ok() const {
  return state_->errors.empty();
}
std::size_t Document::error_count() const {
  return state_->errors.size() + state_->dropped;
}
const std::vector<std::string>& Document::errors() const {
  return state_->errors;
}
const std::map<std::string, Location>& Document::visited() const {
  return state_->visited;
}

Status Document::status() const {
  if (state_->errors.empty()) return Status::Ok();
  std::string msg;
  for (const auto& e : state_->errors) {
    if (!msg.empty()) msg += "\n";
    msg += e;
  }
  if (state_->dropped > 0) msg += fmt::format("\n... and {} more errors", state_->dropped);
  return ParseError(msg);
}

Result<int> Document::CheckFormatVersion(std::initializer_list<int> supported) const {
  std::string list;
  for (int v : supported) list += (list.empty() ? "" : ", ") + std::to_string(v);
  const Node r = root();
  const Node v = r["format_version"];
  if (!r.IsMap() || !v.defined() || v.IsNull()) {
    const Location loc = r.IsMap() ? r.location() : Location{state_->file};
    return Unsupported(
        fmt::format("{}: format_version: missing (expected one of: {})", loc.ToString(), list));
  }
  std::int64_t version = -1;
  const std::string& s = v.IsScalar() ? v.yaml().Scalar() : std::string();
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), version);
  if (!v.IsScalar() || ec != std::errc() || ptr != s.data() + s.size()) {
    return Unsupported(fmt::format("{}: format_version: expected an integer, got {}",
                                   v.location().ToString(), v.Describe()));
  }
  if (std::find(supported.begin(), supported.end(), version) == supported.end()) {
    return Unsupported(
        fmt::format("{}: format_version: unsupported version {} (this build reads version {})",
                    v.location().ToString(), version, list));
  }
  return static_cast<int>(version);
}

std::string LocatedMessage(const std::string& file, const std::map<std::string, Location>& visited,
                           const std::string& path, const std::string& message) {
  // Walk up "a.b[2].c" -> "a.b[2]" -> "a.b" -> "a" until a visited location is found.
  std::string p = path;
  while (!p.empty()) {
    const auto it = visited.find(p);
    if (it != visited.end() && it->second.line > 0) {
      return fmt::format("{}: {}: {}", it->second.ToString(), path, message);
    }
    const auto cut = p.find_last_of(".[");
    if (cut == std::string::npos) break;
    p.resize(cut);
  }
  return fmt::format("{}: {}: {}", file, path.empty() ? "(top level)" : path, message);
}

}  // namespace soi::config
