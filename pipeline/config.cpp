#include "pipeline/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "handrig/core/error.h"
#include "handrig/core/log.h"

namespace handrig {

namespace {

// The one list of option sections, in pipeline order: a section is named after its stage.
template <typename C, typename Visit>
void VisitSections(C& config, Visit&& visit) {
  visit("ingest", config.ingest);
  visit("features", config.features);
  visit("matching", config.matching);
  visit("sfm", config.sfm);
  visit("undistort", config.undistort);
  visit("keypoints2d", config.keypoints2d);
  visit("mvs", config.mvs);
  visit("fusion", config.fusion);
  visit("keypoints3d", config.keypoints3d);
  visit("segment", config.segment);
  visit("mesh", config.mesh);
  visit("skeleton", config.skeleton);
  visit("skin", config.skin);
  visit("texture", config.texture);
  visit("export", config.export_);
}

}  // namespace

const std::vector<std::string>& ConfigSections() {
  static const std::vector<std::string> sections = [] {
    std::vector<std::string> names;
    Config config;
    VisitSections(config, [&](const char* name, auto&) { names.push_back(name); });
    return names;
  }();
  return sections;
}

std::vector<Field> Config::SectionFields(std::string_view section) {
  std::vector<Field> fields;
  VisitSections(*this, [&](const char* name, auto& options) {
    if (section == name) fields = FieldsOf(options);
  });
  return fields;
}

void Config::Check() const {
  VisitSections(*this, [](const char*, const auto& options) { options.Check(); });
}

namespace {

std::string KnownKeys(const std::vector<Field>& fields) {
  std::string out;
  for (const Field& f : fields) out += (out.empty() ? "" : ", ") + f.name;
  return out;
}

void SetField(Config* config, const std::string& section, const std::string& key,
              std::string_view value, const std::string& where) {
  const auto& sections = ConfigSections();
  if (std::find(sections.begin(), sections.end(), section) == sections.end()) {
    std::string known;
    for (const auto& s : sections) known += (known.empty() ? "" : ", ") + s;
    throw InputError(where + ": unknown option section '" + section + "'",
                     "sections with options: " + known);
  }
  auto fields = config->SectionFields(section);
  for (Field& f : fields) {
    if (f.name != key) continue;
    try {
      f.set(value);
    } catch (const InputError& e) {
      throw InputError(
          where + ": " + section + "." + key + ": cannot read '" + std::string(value) + "'",
          e.why());
    }
    return;
  }
  throw InputError(where + ": unknown option '" + section + "." + key + "'",
                   "options of " + section + ": " + KnownKeys(fields));
}

}  // namespace

bool IsKnownKey(Config* config, const std::string& section, const std::string& key) {
  for (const Field& f : config->SectionFields(section))
    if (f.name == key) return true;
  return false;
}

void LoadConfigFile(const std::filesystem::path& path, Config* config, UnknownKeys unknown) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw InputError("cannot read config file " + path.string(), e.what(),
                     "configs/default.yaml shows the format");
  }
  if (root.IsNull()) return;
  if (!root.IsMap())
    throw InputError("config file " + path.string() + " is not a map of sections",
                     "expected `section:` lines with `key: value` entries below them");
  std::vector<std::string> ignored;
  for (const auto& section : root) {
    const std::string name = section.first.as<std::string>();
    if (!section.second.IsMap() && !section.second.IsNull())
      throw InputError(path.string() + ": section '" + name + "' is not a map");
    for (const auto& entry : section.second) {
      if (!entry.second.IsScalar())
        throw InputError(path.string() + ": " + name + "." + entry.first.as<std::string>() +
                         " must be a single value");
      const std::string key = entry.first.as<std::string>();
      if (unknown == UnknownKeys::kWarn && !IsKnownKey(config, name, key)) {
        ignored.push_back(name + "." + key);
        continue;
      }
      SetField(config, name, key, entry.second.Scalar(), path.string());
    }
  }
  if (!ignored.empty())
    spdlog::warn(
        "{}: ignoring options this handrig does not know (another version wrote them?): {}",
        path.string(), fmt::format("{}", fmt::join(ignored, ", ")));
}

void ApplyAssignment(std::string_view assignment, Config* config) {
  const auto eq = assignment.find('=');
  const auto dot = assignment.substr(0, eq).find('.');
  if (eq == std::string_view::npos || dot == std::string_view::npos)
    throw InputError("--set " + std::string(assignment) + ": expected section.key=value",
                     "for example --set features.max_num_features=16000");
  SetField(config, std::string(assignment.substr(0, dot)),
           std::string(assignment.substr(dot + 1, eq - dot - 1)), assignment.substr(eq + 1),
           "--set");
}

std::string DumpConfig(Config& config) {
  std::string out = "# handrig effective configuration (written by the last run)\n";
  for (const auto& section : ConfigSections()) {
    out += section + ":\n";
    for (const Field& f : config.SectionFields(section)) {
      std::string value = f.get();
      if (f.type == "string") value = "\"" + value + "\"";
      out += "  " + f.name + ": " + value + "  # " + f.doc + " (" + f.type + ")\n";
    }
  }
  return out;
}

}  // namespace handrig
