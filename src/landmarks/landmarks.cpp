#include "bodyshape/landmarks/landmarks.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

namespace bodyshape {

namespace embedded {
extern const char* const kHm08LandmarksJson;
}

using nlohmann::json;

int landmark_index(std::string_view name) {
  for (int k = 0; k < kNumLandmarks; ++k) {
    if (kLandmarkNames[static_cast<size_t>(k)] == name) return k;
  }
  return -1;
}

namespace {

json parse_json(std::string_view text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw IOError(source, std::string("not valid JSON: ") + e.what());
  }
}

int vertex_field(const json& j, const char* key, int num_vertices, const std::string& source) {
  if (!j.contains(key) || !j[key].is_number_integer()) {
    throw IOError(source, std::string("\"") + key + "\" must be a vertex index");
  }
  const int v = j[key].get<int>();
  if (v < 0 || v >= num_vertices) {
    throw IOError(source, std::string("\"") + key + "\" = " + std::to_string(v) +
                              " is not a vertex of a " + std::to_string(num_vertices) +
                              "-vertex mesh");
  }
  return v;
}

}  // namespace

TemplateLandmarks parse_template_landmarks(std::string_view text, const std::string& source) {
  const json j = parse_json(text, source);
  if (j.value("format", "") != "bodyshape-template-landmarks") {
    throw IOError(source, "not a bodyshape template landmark file (\"format\" missing or wrong)");
  }
  if (j.value("version", 0) != 1) throw IOError(source, "unsupported version (this build reads 1)");
  TemplateLandmarks t;
  t.topology = j.value("topology", "");
  t.num_vertices = j.value("num_vertices", 0);
  if (t.num_vertices <= 0) throw IOError(source, "\"num_vertices\" must be positive");
  if (!j.contains("landmarks") || !j["landmarks"].is_object()) {
    throw IOError(source, "\"landmarks\" object missing");
  }
  const json& lm = j["landmarks"];
  for (auto it = lm.begin(); it != lm.end(); ++it) {
    if (landmark_index(it.key()) < 0)
      throw IOError(source, "unknown landmark \"" + it.key() + "\"");
  }
  for (int k = 0; k < kNumLandmarks; ++k) {
    const std::string name(kLandmarkNames[static_cast<size_t>(k)]);
    if (!lm.contains(name)) throw IOError(source, "landmark \"" + name + "\" missing");
    t.vertex[static_cast<size_t>(k)] = vertex_field(lm, name.c_str(), t.num_vertices, source);
  }
  if (!j.contains("measurement_levels")) throw IOError(source, "\"measurement_levels\" missing");
  const json& lv = j["measurement_levels"];
  t.chest_level = vertex_field(lv, "chest", t.num_vertices, source);
  t.waist_level = vertex_field(lv, "waist", t.num_vertices, source);
  t.hip_level = vertex_field(lv, "hip", t.num_vertices, source);
  return t;
}

TemplateLandmarks read_template_landmarks(const std::filesystem::path& path) {
  return parse_template_landmarks(read_text_file(path), path.string());
}

const TemplateLandmarks& hm08_landmarks() {
  static const TemplateLandmarks t =
      parse_template_landmarks(embedded::kHm08LandmarksJson, "<embedded data/landmarks/hm08.json>");
  return t;
}

namespace {

LandmarkPositions parse_frame(const json& lm, double to_metres, const std::string& where) {
  if (!lm.is_object()) throw IOError(where, "\"landmarks\" must be an object of name: [x, y, z]");
  for (auto it = lm.begin(); it != lm.end(); ++it) {
    if (landmark_index(it.key()) < 0) {
      throw IOError(where, "unknown landmark \"" + it.key() +
                               "\" (expected the 14 names of docs/LANDMARKS.md)");
    }
  }
  LandmarkPositions P;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const std::string name(kLandmarkNames[static_cast<size_t>(k)]);
    if (!lm.contains(name)) throw IOError(where, "landmark \"" + name + "\" missing");
    const json& p = lm[name];
    if (!p.is_array() || p.size() != 3) {
      throw IOError(where, "landmark \"" + name + "\" must be [x, y, z]");
    }
    for (int c = 0; c < 3; ++c) {
      if (!p[static_cast<size_t>(c)].is_number()) {
        throw IOError(where, "landmark \"" + name + "\" has a non-numeric coordinate");
      }
      const double x = p[static_cast<size_t>(c)].get<double>();
      if (!std::isfinite(x)) throw IOError(where, "landmark \"" + name + "\" is not finite");
      P(k, c) = x * to_metres;
    }
  }
  return P;
}

}  // namespace

std::vector<LandmarkPositions> read_landmarks(const std::filesystem::path& path) {
  const std::string source = path.string();
  const json j = parse_json(read_text_file(path), source);
  if (!j.is_object()) throw IOError(source, "a landmark file is a JSON object");
  if (j.contains("format") && j["format"] != "bodyshape-landmarks") {
    throw IOError(source, "\"format\" is not \"bodyshape-landmarks\"");
  }
  const std::string units = j.value("units", "m");
  double to_metres = 1.0;
  if (units == "cm")
    to_metres = 0.01;
  else if (units == "mm")
    to_metres = 0.001;
  else if (units != "m")
    throw IOError(source, "\"units\" must be \"m\", \"cm\" or \"mm\", not \"" + units + "\"");
  std::vector<LandmarkPositions> frames;
  if (j.contains("frames")) {
    if (!j["frames"].is_array() || j["frames"].empty()) {
      throw IOError(source, "\"frames\" must be a non-empty array");
    }
    for (size_t i = 0; i < j["frames"].size(); ++i) {
      const json& f = j["frames"][i];
      if (!f.is_object() || !f.contains("landmarks")) {
        throw IOError(source, "frame " + std::to_string(i) + " has no \"landmarks\"");
      }
      frames.push_back(
          parse_frame(f["landmarks"], to_metres, source + " (frame " + std::to_string(i) + ")"));
    }
  } else if (j.contains("landmarks")) {
    frames.push_back(parse_frame(j["landmarks"], to_metres, source));
  } else {
    throw IOError(source, "neither \"landmarks\" nor \"frames\" found");
  }
  return frames;
}

void write_landmarks(const std::filesystem::path& path,
                     const std::vector<LandmarkPositions>& frames) {
  if (frames.empty())
    throw InvalidInput("write_landmarks: " + path.string() + ": no frames to write");
  auto frame_json = [](const LandmarkPositions& P) {
    if (!P.allFinite()) throw InvalidInput("write_landmarks: non-finite landmark position");
    json lm = json::object();
    for (int k = 0; k < kNumLandmarks; ++k) {
      lm[std::string(kLandmarkNames[static_cast<size_t>(k)])] = {P(k, 0), P(k, 1), P(k, 2)};
    }
    return lm;
  };
  json j = {{"format", "bodyshape-landmarks"}, {"version", 1}, {"units", "m"}};
  if (frames.size() == 1) {
    j["landmarks"] = frame_json(frames[0]);
  } else {
    j["frames"] = json::array();
    for (const auto& f : frames) j["frames"].push_back({{"landmarks", frame_json(f)}});
  }
  write_text_atomic(path, j.dump(2) + "\n");
}

}  // namespace bodyshape
