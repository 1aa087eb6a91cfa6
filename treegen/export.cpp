// write_glb / write_obj: serialise a Tree, then write it atomically (temp file + fsync + rename).
#include "treegen/treegen.hpp"

#include <tiny_gltf.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <sstream>
#include <system_error>

namespace canopy::treegen {
namespace {

static_assert(std::endian::native == std::endian::little, "glb export copies little-endian bytes");

Error io_error(std::string* msg, const std::string& path, const char* what, int err) {
  if (msg) *msg = std::string("cannot ") + what + " '" + path + "': " + std::generic_category().message(err);
  return Error::Io;
}

bool write_all(int fd, const std::string& data) {
  size_t done = 0;
  while (done < data.size()) {
    ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

Error write_atomic(const std::string& path, const std::string& data, std::string* msg) {
  static std::atomic<unsigned> counter{0};
  std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return io_error(msg, path, "create a temporary file for", errno);
  bool ok = write_all(fd, data) && ::fsync(fd) == 0;
  int err = errno;
  if (::close(fd) != 0 && ok) {
    ok = false;
    err = errno;
  }
  if (ok && ::rename(tmp.c_str(), path.c_str()) == 0) return Error::None;
  if (ok) err = errno;
  ::unlink(tmp.c_str());
  return io_error(msg, path, "write", err);
}

// ---- glTF ---------------------------------------------------------------------------------------
class GlbBuilder {
 public:
  explicit GlbBuilder(tinygltf::Model& m) : m_(m) { m_.buffers.emplace_back(); }

  int add_primitive_mesh(const Mesh& mesh, int lod) {
    tinygltf::Mesh gm;
    gm.name = "lod" + std::to_string(lod);
    add(gm, mesh.wood, 0);
    add(gm, mesh.leaves, 1);
    m_.meshes.push_back(std::move(gm));
    return static_cast<int>(m_.meshes.size()) - 1;
  }

 private:
  std::vector<unsigned char>& data() { return m_.buffers[0].data; }

  int view(const void* bytes, size_t size, int stride, int target) {
    while (data().size() % 4) data().push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = data().size();
    v.byteLength = size;
    v.byteStride = static_cast<size_t>(stride);
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(bytes);
    data().insert(data().end(), p, p + size);
    m_.bufferViews.push_back(v);
    return static_cast<int>(m_.bufferViews.size()) - 1;
  }

  int accessor(int view_index, size_t offset, size_t count, int component, int type) {
    tinygltf::Accessor a;
    a.bufferView = view_index;
    a.byteOffset = offset;
    a.count = count;
    a.componentType = component;
    a.type = type;
    m_.accessors.push_back(a);
    return static_cast<int>(m_.accessors.size()) - 1;
  }

  int indices(const Primitive& p) {
    if (p.vertices.size() > 65535) {
      int v = view(p.indices.data(), p.indices.size() * 4, 0, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      return accessor(v, 0, p.indices.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR);
    }
    std::vector<uint16_t> small(p.indices.begin(), p.indices.end());
    int v = view(small.data(), small.size() * 2, 0, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    return accessor(v, 0, small.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR);
  }

  void add(tinygltf::Mesh& gm, const Primitive& p, int material) {
    if (p.indices.empty()) return;  // glTF forbids empty accessors
    int v = view(p.vertices.data(), p.vertices.size() * sizeof(Vertex), sizeof(Vertex),
                 TINYGLTF_TARGET_ARRAY_BUFFER);
    int pos = accessor(v, 0, p.vertices.size(), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
    int nrm = accessor(v, 12, p.vertices.size(), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
    set_min_max(m_.accessors[static_cast<size_t>(pos)], p);
    tinygltf::Primitive gp;
    gp.attributes["POSITION"] = pos;
    gp.attributes["NORMAL"] = nrm;
    gp.indices = indices(p);
    gp.material = material;
    gp.mode = TINYGLTF_MODE_TRIANGLES;
    gm.primitives.push_back(std::move(gp));
  }

  static void set_min_max(tinygltf::Accessor& a, const Primitive& p) {
    a.minValues.assign(3, 1e30);
    a.maxValues.assign(3, -1e30);
    for (const Vertex& v : p.vertices)
      for (size_t k = 0; k < 3; ++k) {
        a.minValues[k] = std::min(a.minValues[k], static_cast<double>(v.position[k]));
        a.maxValues[k] = std::max(a.maxValues[k], static_cast<double>(v.position[k]));
      }
  }

  tinygltf::Model& m_;
};

tinygltf::Material material(const char* name, double r, double g, double b, bool double_sided) {
  tinygltf::Material mat;
  mat.name = name;
  mat.pbrMetallicRoughness.baseColorFactor = {r, g, b, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.9;
  mat.doubleSided = double_sided;
  return mat;
}

tinygltf::Value scene_extras(const Tree& tree) {
  tinygltf::Value::Object o;
  o["species"] = tinygltf::Value(tree.species);
  o["seed"] = tinygltf::Value(std::to_string(tree.seed));
  o["bounds_radius"] = tinygltf::Value(static_cast<double>(tree.bounds.radius));
  o["bounds_height"] = tinygltf::Value(static_cast<double>(tree.bounds.height));
  return tinygltf::Value(std::move(o));
}

std::string glb_bytes(const Tree& tree) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "canopy-treegen";
  m.materials = {material("wood", 0.36, 0.25, 0.16, false), material("leaves", 0.22, 0.45, 0.15, true)};
  GlbBuilder b(m);
  tinygltf::Scene scene;
  scene.name = tree.species;
  scene.extras = scene_extras(tree);
  for (size_t k = 0; k < tree.lods.size(); ++k) {
    tinygltf::Node node;
    node.name = "_LOD" + std::to_string(k);
    node.mesh = b.add_primitive_mesh(tree.lods[k], static_cast<int>(k));
    m.nodes.push_back(std::move(node));
    scene.nodes.push_back(static_cast<int>(k));
  }
  m.scenes.push_back(std::move(scene));
  m.defaultScene = 0;
  std::ostringstream os;
  tinygltf::TinyGLTF gltf;
  gltf.WriteGltfSceneToStream(&m, os, false, true);
  return os.str();
}

// ---- OBJ ----------------------------------------------------------------------------------------
void append_floats(std::string& s, const char* tag, const float* v) {
  char buf[64];
  s += tag;
  for (int k = 0; k < 3; ++k) {
    buf[0] = ' ';
    auto r = std::to_chars(buf + 1, buf + sizeof(buf), v[k]);
    s.append(buf, r.ptr);
  }
  s += '\n';
}

void append_object(std::string& s, const char* name, const Primitive& p, size_t base) {
  s += "o ";
  s += name;
  s += '\n';
  for (const Vertex& v : p.vertices) append_floats(s, "v", v.position);
  for (const Vertex& v : p.vertices) append_floats(s, "vn", v.normal);
  for (size_t i = 0; i + 2 < p.indices.size(); i += 3) {
    s += 'f';
    for (size_t k = 0; k < 3; ++k) {
      std::string n = std::to_string(base + p.indices[i + k] + 1);
      s += ' ' + n + "//" + n;
    }
    s += '\n';
  }
}

std::string obj_text(const Tree& tree) {
  const Mesh& m = tree.lods[0];
  std::string s = "# canopy-treegen " + tree.species + " seed " + std::to_string(tree.seed) +
                  ", LOD0, Y up, metres, pivot at the trunk base\n";
  append_object(s, "wood", m.wood, 0);
  append_object(s, "leaves", m.leaves, m.wood.vertices.size());
  return s;
}

}  // namespace

Error write_glb(const Tree& tree, const std::string& path, std::string* detail_msg) {
  if (tree.lods.empty()) return Error::EmptyTree;
  return write_atomic(path, glb_bytes(tree), detail_msg);
}

Error write_obj(const Tree& tree, const std::string& path, std::string* detail_msg) {
  if (tree.lods.empty()) return Error::EmptyTree;
  return write_atomic(path, obj_text(tree), detail_msg);
}

}  // namespace canopy::treegen
