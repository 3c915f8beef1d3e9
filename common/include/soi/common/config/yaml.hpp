// Human-written YAML files (configs, scenes, floor plans) with errors that say where and what:
//
//   scene.yaml:14:17: rooms[2].walls.height: expected a number in metres > 0, got 'abc'
//
// A Document owns the parsed file and the list of errors found while reading it; a Node is a
// view of one YAML node with its field path. Accessors never throw: on a missing or malformed
// value they record an error (file, line, column, field path, what was expected, what was
// there) and return a fallback, so one pass reports every problem in a file; the caller checks
// Document::status() at the end.
//
//   SOI_ASSIGN_OR_RETURN(auto doc, config::Document::LoadFile(path));
//   SOI_RETURN_IF_ERROR(doc.CheckFormatVersion({1}));
//   const config::Node root = doc.root();
//   root.ExpectMap({"format_version", "rate_hz", "mode"});
//   const double rate = root.Number("rate_hz", config::NumberSpec::Positive("Hz"), 30.0);
//   const Mode mode = root.Enum<Mode>("mode", {{"auto", Mode::kAuto}, {"manual", Mode::kManual}});
//   SOI_RETURN_IF_ERROR(doc.status());
//
// Thread-safety: a Document and its Nodes are bound to one thread at a time.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::config {

// Where a value is in a file; line and column count from 1 (0 = unknown).
struct Location {
  std::string file;
  int line = 0;
  int column = 0;
  // "file:line:column", "file" when the position is unknown.
  std::string ToString() const;
};

// What a number must be; Describe() gives the words of the error message.
struct NumberSpec {
  std::string unit;  // "metres": "expected a number in metres > 0"
  std::optional<double> min, max;
  bool min_exclusive = false, max_exclusive = false;

  static NumberSpec Any(std::string unit = "") { return {std::move(unit), {}, {}}; }
  static NumberSpec Positive(std::string unit = "") { return {std::move(unit), 0.0, {}, true}; }
  static NumberSpec NonNegative(std::string unit = "") { return {std::move(unit), 0.0, {}}; }
  // lo <= x <= hi
  static NumberSpec Range(double lo, double hi, std::string unit = "") {
    return {std::move(unit), lo, hi};
  }
  bool Accepts(double x) const;
  std::string Describe() const;  // "a number in metres > 0", "a number in [0, 1]"
};

struct LoadLimits {
  std::size_t max_bytes = 16u << 20;
  // Nesting (flow brackets plus block indentation) allowed before yaml-cpp sees the text;
  // the parser recurses once per level, so this keeps hostile input from exhausting the stack.
  int max_flow_depth = 32;
  int max_indent_columns = 160;
  std::size_t max_errors = 25;  // errors kept; later ones are counted only
};

// Damerau (optimal string alignment) edit distance, for "did you mean" suggestions.
std::size_t EditDistance(std::string_view a, std::string_view b);
// The candidate nearest to `word` when it is close enough to be a likely typo, else empty.
std::string NearestWord(std::string_view word, std::span<const std::string_view> candidates);

class Document;

class Node {
 public:
  Node() = default;
  Node(const Node&) = default;
  Node(Node&&) = default;
  // YAML::Node's own assignment writes through to the node it refers to; a config::Node is a
  // view, so assignment rebinds instead.
  Node& operator=(const Node& other);
  Node& operator=(Node&& other) noexcept;
  ~Node() = default;

  bool defined() const { return node_.IsDefined(); }  // present in the file (may be null)
  bool IsNull() const { return node_.IsNull(); }
  bool IsMap() const { return node_.IsMap(); }
  bool IsSequence() const { return node_.IsSequence(); }
  bool IsScalar() const { return node_.IsScalar(); }
  const std::string& path() const { return path_; }  // "rooms[2].walls.height"
  Location location() const;
  const YAML::Node& yaml() const { return node_; }
  // What is there, for messages: "'abc'", "a map", "a sequence of 3", "null", "nothing".
  std::string Describe() const;

  // Records "<location>: <path>: <message>".
  void Error(const std::string& message) const;
  // Records "<location>: <path>: expected <what>, got <Describe()>".
  void ErrorExpected(const std::string& what) const;

  // --- maps
  // Checks that this is a map whose keys are all in `allowed`; reports a non-map, duplicate
  // keys and unknown keys (with the nearest allowed key). Returns whether this is a map.
  bool ExpectMap(std::initializer_list<std::string_view> allowed) const;
  bool ExpectMap(std::span<const std::string_view> allowed) const;
  bool Has(std::string_view key) const;                       // present and not null
  Node operator[](std::string_view key) const;                // undefined Node when absent
  std::vector<std::pair<std::string, Node>> Entries() const;  // a map's entries in file order

  // --- sequences
  // Checks that this is a sequence with min_size..max_size elements (max 0 = no limit) and
  // returns its elements; reports and returns {} otherwise.
  std::vector<Node> Elements(std::size_t min_size = 0, std::size_t max_size = 0) const;

  // --- this node's scalar value; report and return `fallback` when it does not fit
  double AsNumber(const NumberSpec& spec, double fallback = 0.0) const;
  std::int64_t AsInteger(std::int64_t min, std::int64_t max, std::int64_t fallback = 0) const;
  std::string AsString(bool allow_empty = false) const;
  bool AsBool(bool fallback = false) const;
  // Index into `names`; reports "expected one of a, b, c, got 'x'" (+ nearest name).
  std::size_t AsEnumIndex(std::span<const std::string_view> names, std::size_t fallback = 0) const;
  // A sequence of exactly `count` numbers (any count when 0), e.g. a point [x, y, z].
  std::vector<double> AsNumbers(const NumberSpec& spec, std::size_t count) const;

  // --- fields of a map. The two-argument forms require the field (reporting "missing required
  // field"); the forms with a default return it when the field is absent or null.
  double Number(std::string_view key, const NumberSpec& spec) const;
  double Number(std::string_view key, const NumberSpec& spec, double default_value) const;
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max) const;
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max,
                       std::int64_t default_value) const;
  std::string String(std::string_view key) const;
  std::string String(std::string_view key, std::string default_value) const;
  bool Bool(std::string_view key, bool default_value) const;
  std::vector<double> Numbers(std::string_view key, const NumberSpec& spec,
                              std::size_t count) const;
  std::vector<double> Numbers(std::string_view key, const NumberSpec& spec, std::size_t count,
                              std::vector<double> default_value) const;

  template <typename E>
  using EnumTable = std::initializer_list<std::pair<std::string_view, E>>;
  template <typename E>
  E Enum(std::string_view key, EnumTable<E> table) const {
    return EnumImpl(key, table, static_cast<const E*>(nullptr));
  }
  template <typename E>
  E Enum(std::string_view key, EnumTable<E> table, E default_value) const {
    return EnumImpl(key, table, &default_value);
  }

  // The field, reporting "missing required field" when absent (the Node is then undefined).
  Node Required(std::string_view key, std::string_view what) const;

 private:
  friend class Document;
  struct State;
  Node(const YAML::Node& node, std::string path, State* state)
      : node_(node), path_(std::move(path)), state_(state) {}
  std::string ChildPath(std::string_view key) const;
  template <typename E>
  E EnumImpl(std::string_view key, EnumTable<E> table, const E* default_value) const {
    std::vector<std::string_view> names;
    for (const auto& [name, value] : table) names.push_back(name);
    const Node child = (*this)[key];
    if (!child.defined() || child.IsNull()) {
      if (default_value) return *default_value;
      Required(key, "one of " + JoinNames(names));
      return table.begin()->second;
    }
    return (table.begin() + child.AsEnumIndex(names))->second;
  }
  static std::string JoinNames(std::span<const std::string_view> names);

  YAML::Node node_;
  std::string path_;
  State* state_ = nullptr;
};

class Document {
 public:
  // Reads and parses a file. Fails with kNotFound / kIoError when it cannot be read and with
  // kParseError (file, line, column, what the parser expected) on a YAML syntax error.
  static Result<Document> LoadFile(const std::filesystem::path& path, const LoadLimits& = {});
  // Parses text held in memory; `name` stands for the file name in messages.
  static Result<Document> LoadString(std::string_view text, std::string name,
                                     const LoadLimits& = {});

  Node root() const;
  const std::string& file() const;

  // Errors recorded so far through any Node of this document.
  bool ok() const;
  std::size_t error_count() const;
  const std::vector<std::string>& errors() const;
  // Ok, or kParseError with every recorded message, one per line.
  Status status() const;

  // Reads the top-level integer `format_version` and checks it is one of `supported`.
  // A missing, malformed or unknown version fails at once with kUnsupported (an unknown
  // version means the rest of the file cannot be trusted to mean what this reader thinks).
  Result<int> CheckFormatVersion(std::initializer_list<int> supported) const;

  // Location of every node visited so far, by field path; lets later validation name the
  // line of a field after the YAML is gone.
  const std::map<std::string, Location>& visited() const;

 private:
  explicit Document(std::shared_ptr<Node::State> state) : state_(std::move(state)) {}
  std::shared_ptr<Node::State> state_;
};

// "file:line:col: path: message", with the location of `path` or of its nearest visited
// ancestor in `visited` (just "file: path: message" when none is known).
std::string LocatedMessage(const std::string& file, const std::map<std::string, Location>& visited,
                           const std::string& path, const std::string& message);

}  // namespace soi::config
