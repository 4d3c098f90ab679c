// One config mechanism for every config struct: a struct lists its
// fields once, in a member `void Describe(ConfigFields* f)`, one row per field:
//
//   void ObsConfig::Describe(ConfigFields* f) {
//     f->Add("n_obs_steps", &n_obs_steps);
//     f->Add("image_size", &image_size);
//   }
//   void PolicyConfig::Describe(ConfigFields* f) {
//     f->Add("policy", &policy);
//     f->Section("obs", &obs);  // obs.n_obs_steps, obs.image_size
//   }
//
// That one table drives reading YAML (unknown keys are rejected with the list of known ones),
// writing the fully expanded YAML, flattening to "section.key" -> value for comparisons, and the
// error messages, so a field added to Describe is covered by all of them.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "common/config.h"
#include "common/error.h"

namespace mtp {

// The shortest of %.15g / %.17g that reads back as exactly `value` ("0.1", not
// "0.10000000000000001"), so expanded configs stay readable and still round-trip.
std::string ShortestDouble(double value);

class ConfigFields {
 public:
  // A leaf field at the current section: read with YAML's conversion of T, written back as is.
  template <typename T>
  void Add(const std::string& key, T* value) {
    AddCustom(
        key,
        [value](const YAML::Node& node, const std::string& where) {
          try {
            *value = node.as<T>();
          } catch (const YAML::Exception&) {
            throw InputError(
                Msg("config key '", where, "' has a bad value '", YAML::Dump(node), "'"));
          }
        },
        [value] {
          if constexpr (std::is_floating_point_v<T>) return YAML::Node(ShortestDouble(*value));
          YAML::Node n(*value);
          if constexpr (!std::is_arithmetic_v<T> && !std::is_same_v<T, std::string>) {
            n.SetStyle(YAML::EmitterStyle::Flow);
          }
          return n;
        });
  }
  // A fixed-size vector as a YAML sequence of N numbers.
  template <typename Scalar, int N>
  void Add(const std::string& key, Eigen::Matrix<Scalar, N, 1>* value) {
    static_assert(N > 0, "fixed-size vectors only");
    AddCustom(
        key,
        [value](const YAML::Node& node, const std::string& where) {
          std::vector<Scalar> v;
          try {
            v = node.as<std::vector<Scalar>>();
          } catch (const YAML::Exception&) {
          }
          if (static_cast<int>(v.size()) != N) {
            throw InputError(Msg("config key '", where, "' must be a list of ", N,
                                 " numbers, got '", YAML::Dump(node), "'"));
          }
          for (int i = 0; i < N; ++i) (*value)[i] = v[i];
        },
        [value] {
          YAML::Node n(YAML::NodeType::Sequence);
          for (int i = 0; i < N; ++i) {
            if constexpr (std::is_floating_point_v<Scalar>) {
              n.push_back(YAML::Node(ShortestDouble((*value)[i])));
            } else {
              n.push_back((*value)[i]);
            }
          }
          n.SetStyle(YAML::EmitterStyle::Flow);
          return n;
        });
  }
  // A leaf with its own YAML form: `read(node, where)` parses the value (where = "a.b.key" for
  // errors), `write()` returns it.
  void AddCustom(const std::string& key,
                 std::function<void(const YAML::Node&, const std::string&)> read,
                 std::function<YAML::Node()> write);
  // The fields of a nested config struct under `name` (its Describe() adds them).
  template <typename C>
  void Section(const std::string& name, C* sub) {
    const std::string saved = prefix_;
    prefix_ = Path(name);
    sections_.push_back(prefix_);
    sub->Describe(this);
    prefix_ = saved;
  }

  // Overlays `node` (a map, or null = nothing) onto the described struct. InputError naming the
  // key path for unknown keys, non-map sections and bad values.
  void Apply(const YAML::Node& node) const;
  // Every field as YAML (defaults included), in Describe() order.
  YAML::Node ToYaml() const;
  // Every field as "section.key" -> its YAML text.
  std::map<std::string, std::string> Flatten() const;

 private:
  struct Field {
    std::string path;  // "key" or "section.key" (sections may nest)
    std::function<void(const YAML::Node&, const std::string&)> read;
    std::function<YAML::Node()> write;
  };
  std::string Path(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  std::string prefix_;
  std::vector<std::string> sections_;
  std::vector<Field> fields_;
};

// The described fields of a config struct C (C::Describe(ConfigFields*) binds its members).
template <typename C>
ConfigFields FieldsOf(C* config) {
  ConfigFields f;
  config->Describe(&f);
  return f;
}

// Overlays YAML onto `*config` (unknown keys rejected); `what` prefixes errors (e.g. a file).
template <typename C>
void ApplyYaml(const YAML::Node& node, C* config, const std::string& what = "") {
  try {
    FieldsOf(config).Apply(node);
  } catch (const InputError& e) {
    if (what.empty()) throw;
    throw InputError(Msg(what, ": ", e.what()));
  }
}

// Overlays a YAML file onto `*config`; errors name the file.
template <typename C>
void ApplyYamlFile(const std::string& path, C* config) {
  ApplyYaml(LoadYamlFile(path), config, Msg("config '", path, "'"));
}

// Parses YAML text (e.g. a copy stored in a checkpoint or record) over C's defaults; `where`
// names the source in errors.
YAML::Node ParseYamlText(const std::string& text, const std::string& where);
template <typename C>
C FromYamlText(const std::string& text, const std::string& where) {
  C config;
  ApplyYaml(ParseYamlText(text, where), &config, where);
  return config;
}

// Emits a YAML node as text.
std::string EmitYaml(const YAML::Node& node);

// The fully expanded config as YAML text (every field, defaults included).
template <typename C>
std::string ToYamlText(const C& config) {
  C copy = config;
  return EmitYaml(FieldsOf(&copy).ToYaml()) + "\n";
}

// Every field as "section.key" -> value text, for comparing two configs.
template <typename C>
std::map<std::string, std::string> FlattenConfig(const C& config) {
  C copy = config;
  return FieldsOf(&copy).Flatten();
}

// "a, b, c": the known names listed in error messages.
std::string JoinNames(const std::vector<std::string>& names);

// The one message for a name that is not among the known ones:
// "[<where>: ]unknown <what> '<name>' (known[ <known_label>]: a, b, c)".
std::string UnknownName(const std::string& what, const std::string& name,
                        const std::vector<std::string>& known, const std::string& where = "",
                        const std::string& known_label = "");

}  // namespace mtp
