#include "services/common/lcm_wire_check.h"

#include <cctype>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "services/common/lcm_schemas.h"  // generated: kLcmSchemaSources

namespace msact {
namespace {

enum class Primitive { kInt8, kInt16, kInt32, kInt64, kFloat, kDouble, kBoolean, kByte, kString };

struct Dimension {
  int fixed = -1;        // literal size, or -1
  int field_index = -1;  // index of the integer field holding the size
};

struct Field {
  Primitive type;
  std::string name;
  std::vector<Dimension> dims;  // empty: scalar
};

struct Schema {
  std::vector<Field> fields;
  uint64_t fingerprint = 0;
};

int PrimitiveSize(Primitive type) {
  switch (type) {
    case Primitive::kInt8:
    case Primitive::kBoolean:
    case Primitive::kByte:
      return 1;
    case Primitive::kInt16:
      return 2;
    case Primitive::kInt32:
    case Primitive::kFloat:
      return 4;
    case Primitive::kInt64:
    case Primitive::kDouble:
      return 8;
    case Primitive::kString:
      return 5;  // minimum: int32 length + NUL
  }
  return 1;
}

Primitive ParsePrimitive(const std::string& name) {
  static const std::map<std::string, Primitive> kTypes = {
      {"int8_t", Primitive::kInt8},     {"int16_t", Primitive::kInt16},
      {"int32_t", Primitive::kInt32},   {"int64_t", Primitive::kInt64},
      {"float", Primitive::kFloat},     {"double", Primitive::kDouble},
      {"boolean", Primitive::kBoolean}, {"byte", Primitive::kByte},
      {"string", Primitive::kString}};
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) {
    throw std::logic_error("lcm_wire_check: unsupported field type " + name +
                           " (only primitive fields are supported)");
  }
  return it->second;
}

// LCM's fingerprint of a struct with primitive members only (lcm-gen's algorithm): a hash over
// member names, type names and dimension modes, then rotated.
// lcm-gen computes this on a signed int64, so the right shift is arithmetic and `c` is a signed
// char.
uint64_t HashUpdate(uint64_t v, char c) {
  const uint64_t shifted = static_cast<uint64_t>(static_cast<int64_t>(v) >> 55);
  return ((v << 8) ^ shifted) +
         static_cast<uint64_t>(static_cast<int64_t>(static_cast<signed char>(c)));
}
uint64_t HashString(uint64_t v, const std::string& s) {
  v = HashUpdate(v, static_cast<char>(s.size()));
  for (char c : s) v = HashUpdate(v, c);
  return v;
}

uint64_t Fingerprint(const std::vector<Field>& fields, const std::vector<std::string>& type_names) {
  uint64_t v = 0x12345678;
  for (size_t i = 0; i < fields.size(); ++i) {
    const Field& f = fields[i];
    v = HashString(v, f.name);
    // Primitive types contribute their type name too (lcm-gen: only for primitives).
    v = HashString(v, type_names[i]);
    v = HashUpdate(v, static_cast<char>(f.dims.size()));
    for (const Dimension& d : f.dims) {
      v = HashUpdate(v, static_cast<char>(d.fixed >= 0 ? 0 : 1));  // LCM_CONST = 0, LCM_VAR = 1
      v = HashString(v, d.fixed >= 0 ? std::to_string(d.fixed) : fields[d.field_index].name);
    }
  }
  // Struct has no nested non-primitive members, so the fingerprint is just the rotated hash.
  return (v << 1) + ((v >> 63) & 1);
}

std::map<std::string, Schema> ParseSchemas() {
  std::map<std::string, Schema> schemas;
  const std::regex comment("//[^\n]*|/\\*[\\s\\S]*?\\*/");
  const std::regex structure("struct\\s+(\\w+)\\s*\\{([^}]*)\\}");
  const std::regex member("^\\s*(\\w+)\\s+(\\w+)\\s*((?:\\[\\s*\\w+\\s*\\]\\s*)*)\\s*$");
  const std::regex dimension("\\[\\s*(\\w+)\\s*\\]");
  for (const char* source : kLcmSchemaSources) {
    const std::string text = std::regex_replace(source, comment, "");
    for (std::sregex_iterator it(text.begin(), text.end(), structure), end; it != end; ++it) {
      Schema schema;
      std::vector<std::string> type_names;
      std::stringstream body((*it)[2].str());
      for (std::string statement; std::getline(body, statement, ';');) {
        std::smatch m;
        if (statement.find("const ") != std::string::npos) continue;
        if (!std::regex_match(statement, m, member)) continue;
        Field field{ParsePrimitive(m[1]), m[2], {}};
        const std::string dims = m[3];
        for (std::sregex_iterator d(dims.begin(), dims.end(), dimension), dend; d != dend; ++d) {
          const std::string size = (*d)[1];
          Dimension dim;
          if (std::isdigit(static_cast<unsigned char>(size[0]))) {
            dim.fixed = std::stoi(size);
          } else {
            for (size_t i = 0; i < schema.fields.size(); ++i) {
              if (schema.fields[i].name == size) dim.field_index = static_cast<int>(i);
            }
            if (dim.field_index < 0) {
              throw std::logic_error("lcm_wire_check: unknown size field " + size);
            }
          }
          field.dims.push_back(dim);
        }
        type_names.push_back(m[1]);
        schema.fields.push_back(field);
      }
      schema.fingerprint = Fingerprint(schema.fields, type_names);
      schemas[(*it)[1].str()] = schema;
    }
  }
  return schemas;
}

const std::map<std::string, Schema>& Schemas() {
  static const std::map<std::string, Schema> schemas = ParseSchemas();
  return schemas;
}

class Reader {
 public:
  Reader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  size_t remaining() const { return size_ - pos_; }
  bool Skip(size_t bytes) {
    if (bytes > remaining()) return false;
    pos_ += bytes;
    return true;
  }
  bool ReadInteger(int bytes, int64_t* value) {
    if (static_cast<size_t>(bytes) > remaining()) return false;
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | data_[pos_ + i];
    pos_ += bytes;
    // Sign-extend from the field width.
    const int shift = 64 - 8 * bytes;
    *value = static_cast<int64_t>(v << shift) >> shift;
    return true;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace

std::string CheckLcmWireFormat(const std::string& type_name, const void* data, size_t size) {
  const auto& schemas = Schemas();
  const auto it = schemas.find(type_name);
  if (it == schemas.end()) return "no embedded definition for type " + type_name;
  const Schema& schema = it->second;
  Reader reader(static_cast<const uint8_t*>(data), size);
  int64_t fingerprint = 0;
  if (!reader.ReadInteger(8, &fingerprint)) return "shorter than the 8-byte fingerprint";
  if (static_cast<uint64_t>(fingerprint) != schema.fingerprint) return "fingerprint mismatch";
  std::vector<int64_t> values(schema.fields.size(), 0);
  for (size_t i = 0; i < schema.fields.size(); ++i) {
    const Field& field = schema.fields[i];
    int64_t count = 1;
    for (const Dimension& dim : field.dims) {
      const int64_t n = dim.fixed >= 0 ? dim.fixed : values[dim.field_index];
      if (n < 0) return "negative length for " + field.name;
      count *= n;
      // Every element takes at least one byte, so a count beyond the bytes left is a lie; this
      // also keeps the product from overflowing.
      if (count > static_cast<int64_t>(size)) {
        return "length of " + field.name + " exceeds the message size";
      }
    }
    if (field.type == Primitive::kString) {
      for (int64_t k = 0; k < count; ++k) {
        int64_t length = 0;
        if (!reader.ReadInteger(4, &length)) return "truncated in string " + field.name;
        if (length < 1 || !reader.Skip(static_cast<size_t>(length))) {
          return "bad or truncated string " + field.name;
        }
      }
      continue;
    }
    const int element = PrimitiveSize(field.type);
    if (field.dims.empty() && field.type != Primitive::kFloat && field.type != Primitive::kDouble) {
      if (!reader.ReadInteger(element, &values[i])) return "truncated at field " + field.name;
      continue;
    }
    if (static_cast<size_t>(count) * element > reader.remaining() ||
        !reader.Skip(static_cast<size_t>(count) * element)) {
      return "truncated in field " + field.name;
    }
  }
  if (reader.remaining() != 0) {
    return std::to_string(reader.remaining()) + " trailing bytes after the last field";
  }
  return {};
}

std::string EmbeddedLcmTypeNames() {
  std::string names;
  for (const auto& [name, schema] : Schemas()) names += (names.empty() ? "" : ",") + name;
  return names;
}

}  // namespace msact
