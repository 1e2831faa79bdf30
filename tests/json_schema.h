// A JSON Schema (draft 2020-12) validator for the keywords bodyshape's schemas use, so that a
// test can check real output against docs/*.schema.json with nothing but nlohmann_json. A schema
// keyword outside that set is an error, never silently ignored.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace bodyshape::testing {

class JsonSchema {
 public:
  explicit JsonSchema(nlohmann::json schema) : root_(std::move(schema)) {}

  /// The violations of `value` (empty: valid), each as "<JSON pointer>: <what>".
  std::vector<std::string> errors(const nlohmann::json& value) const {
    std::vector<std::string> out;
    check(root_, value, "", out);
    return out;
  }

 private:
  const nlohmann::json& resolve(const std::string& ref) const {
    if (ref.rfind("#/", 0) != 0) throw std::invalid_argument("unsupported $ref " + ref);
    return root_.at(nlohmann::json::json_pointer(ref.substr(1)));
  }

  static bool has_type(const nlohmann::json& v, const std::string& type) {
    if (type == "object") return v.is_object();
    if (type == "array") return v.is_array();
    if (type == "string") return v.is_string();
    if (type == "boolean") return v.is_boolean();
    if (type == "null") return v.is_null();
    if (type == "number") return v.is_number();
    if (type == "integer")
      return v.is_number_integer() ||
             (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>());
    throw std::invalid_argument("unknown type " + type);
  }

  bool valid(const nlohmann::json& s, const nlohmann::json& v, const std::string& at) const {
    std::vector<std::string> e;
    check(s, v, at, e);
    return e.empty();
  }

  void check(const nlohmann::json& s, const nlohmann::json& v, const std::string& at,
             std::vector<std::string>& out) const {
    static const std::set<std::string> kKnown = {"$schema",   "$defs",
                                                 "title",     "description",
                                                 "type",      "const",
                                                 "enum",      "properties",
                                                 "required",  "additionalProperties",
                                                 "items",     "minItems",
                                                 "maxItems",  "minimum",
                                                 "maximum",   "exclusiveMinimum",
                                                 "minLength", "pattern",
                                                 "not",       "anyOf",
                                                 "allOf",     "if",
                                                 "then",      "$ref"};
    for (const auto& [key, unused] : s.items())
      if (!kKnown.count(key)) throw std::invalid_argument("unsupported schema keyword " + key);
    const auto fail = [&](const std::string& what) {
      out.push_back((at.empty() ? "/" : at) + ": " + what);
    };
    if (s.contains("$ref")) check(resolve(s["$ref"]), v, at, out);
    if (s.contains("type") && !has_type(v, s["type"])) {
      fail("not of type " + s["type"].get<std::string>());
      return;
    }
    if (s.contains("const") && v != s["const"]) fail("is not " + s["const"].dump());
    if (s.contains("enum")) {
      bool any = false;
      for (const auto& e : s["enum"]) any = any || v == e;
      if (!any) fail(v.dump() + " is not one of " + s["enum"].dump());
    }
    if (v.is_number()) {
      const double x = v.get<double>();
      if (s.contains("minimum") && x < s["minimum"].get<double>()) fail("below the minimum");
      if (s.contains("maximum") && x > s["maximum"].get<double>()) fail("above the maximum");
      if (s.contains("exclusiveMinimum") && x <= s["exclusiveMinimum"].get<double>())
        fail("not above the exclusive minimum");
    }
    if (v.is_string()) {
      const std::string& t = v.get_ref<const std::string&>();
      if (s.contains("minLength") && t.size() < s["minLength"].get<size_t>()) fail("too short");
      if (s.contains("pattern") &&
          !std::regex_search(t, std::regex(s["pattern"].get<std::string>())))
        fail("does not match " + s["pattern"].get<std::string>());
    }
    if (v.is_array()) {
      if (s.contains("minItems") && v.size() < s["minItems"].get<size_t>()) fail("too few items");
      if (s.contains("maxItems") && v.size() > s["maxItems"].get<size_t>()) fail("too many items");
      if (s.contains("items"))
        for (size_t i = 0; i < v.size(); ++i)
          check(s["items"], v[i], at + "/" + std::to_string(i), out);
    }
    if (v.is_object()) {
      if (s.contains("required"))
        for (const auto& r : s["required"])
          if (!v.contains(r.get<std::string>())) fail("lacks \"" + r.get<std::string>() + "\"");
      const nlohmann::json props = s.value("properties", nlohmann::json::object());
      for (const auto& [key, value] : v.items()) {
        if (props.contains(key))
          check(props[key], value, at + "/" + key, out);
        else if (s.contains("additionalProperties") && s["additionalProperties"] == false)
          fail("has the undocumented field \"" + key + "\"");
      }
    }
    if (s.contains("not") && valid(s["not"], v, at)) fail("matches a forbidden form");
    if (s.contains("anyOf")) {
      bool any = false;
      for (const auto& sub : s["anyOf"]) any = any || valid(sub, v, at);
      if (!any) fail("matches none of anyOf");
    }
    if (s.contains("allOf"))
      for (const auto& sub : s["allOf"]) check(sub, v, at, out);
    if (s.contains("if") && s.contains("then") && valid(s["if"], v, at))
      check(s["then"], v, at, out);
  }

  nlohmann::json root_;
};

}  // namespace bodyshape::testing
