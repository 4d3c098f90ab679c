#include "common/config_fields.h"

#include <cstdio>
#include <cstdlib>
#include <set>

namespace mtp {
namespace {

std::string Parent(const std::string& path) {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? "" : path.substr(0, dot);
}

std::string Leaf(const std::string& path) {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? path : path.substr(dot + 1);
}

std::vector<std::string> Split(const std::string& path) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    parts.push_back(path.substr(start, dot - start));
    if (dot == std::string::npos) return parts;
    start = dot + 1;
  }
}

// node[a][b]... for a dotted path; an undefined node if any part is missing.
YAML::Node Lookup(const YAML::Node& root, const std::string& path) {
  YAML::Node n = root;
  for (const auto& part : Split(path)) {
    const YAML::Node& c = n;  // const access: never inserts the key
    if (!c.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node child = c[part];
    if (!child) return YAML::Node(YAML::NodeType::Undefined);
    n.reset(child);
  }
  return n;
}

}  // namespace

std::string ShortestDouble(double value) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", value);
  if (std::strtod(buf, nullptr) != value) std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

void ConfigFields::AddCustom(const std::string& key,
                             std::function<void(const YAML::Node&, const std::string&)> read,
                             std::function<YAML::Node()> write) {
  fields_.push_back(Field{Path(key), std::move(read), std::move(write)});
}

void ConfigFields::Apply(const YAML::Node& node) const {
  if (!node || node.IsNull()) return;
  if (!node.IsMap()) throw InputError("config must be a YAML map of keys");
  // The known children of every section ("" = top level).
  std::map<std::string, std::set<std::string>> known;
  known[""];
  auto register_path = [&](const std::string& path) {
    for (std::string p = path; !p.empty(); p = Parent(p)) known[Parent(p)].insert(Leaf(p));
  };
  for (const auto& s : sections_) {
    register_path(s);
    known[s];
  }
  for (const auto& f : fields_) register_path(f.path);
  for (const auto& [section, keys] : known) {
    const YAML::Node sub = section.empty() ? node : Lookup(node, section);
    if (!sub || sub.IsNull()) continue;
    if (!sub.IsMap()) throw InputError(Msg("config key '", section, "' must be a map of keys"));
    RejectUnknownKeys(sub, section, keys);
  }
  for (const auto& f : fields_) {
    const YAML::Node value = Lookup(node, f.path);
    if (value) f.read(value, f.path);
  }
}

YAML::Node ConfigFields::ToYaml() const {
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& f : fields_) {
    YAML::Node n = root;
    const auto parts = Split(f.path);
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      if (!n[parts[i]]) n[parts[i]] = YAML::Node(YAML::NodeType::Map);
      n.reset(n[parts[i]]);
    }
    n[parts.back()] = f.write();
  }
  return root;
}

std::map<std::string, std::string> ConfigFields::Flatten() const {
  std::map<std::string, std::string> flat;
  for (const auto& f : fields_) flat[f.path] = EmitYaml(f.write());
  return flat;
}

YAML::Node ParseYamlText(const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(Msg(where, ": not valid YAML: ", e.what()));
  }
}

std::string EmitYaml(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return out.c_str();
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  return list;
}

std::string UnknownName(const std::string& what, const std::string& name,
                        const std::vector<std::string>& known, const std::string& where,
                        const std::string& known_label) {
  return (where.empty() ? "" : where + ": ") + "unknown " + what + " '" + name + "' (known" +
         (known_label.empty() ? "" : " " + known_label) + ": " + JoinNames(known) + ")";
}

}  // namespace mtp
