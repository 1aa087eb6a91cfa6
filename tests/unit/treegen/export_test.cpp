// treegen export: .glb round trip through tinygltf, index width, OBJ, atomic writes, io errors.
#include "treegen/treegen.hpp"

#include <tiny_gltf.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace tg = canopy::treegen;
namespace fs = std::filesystem;

namespace {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "treegen-test-XXXXXX").string();
    path_ = mkdtemp(tmpl.data()) ? tmpl : std::string();
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  size_t entries() const {
    return static_cast<size_t>(std::distance(fs::directory_iterator(path_), fs::directory_iterator()));
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

tinygltf::Model load_glb(const std::string& path) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  return m;
}

size_t accessor_count(const tinygltf::Model& m, int index) {
  return m.accessors.at(static_cast<size_t>(index)).count;
}

// Indices of one glTF primitive, widened to uint32.
std::vector<uint32_t> read_indices(const tinygltf::Model& m, const tinygltf::Primitive& p) {
  const tinygltf::Accessor& a = m.accessors.at(static_cast<size_t>(p.indices));
  const tinygltf::BufferView& v = m.bufferViews.at(static_cast<size_t>(a.bufferView));
  const unsigned char* base = m.buffers.at(0).data.data() + v.byteOffset + a.byteOffset;
  std::vector<uint32_t> out(a.count);
  for (size_t i = 0; i < a.count; ++i) {
    if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      uint16_t x;
      std::memcpy(&x, base + 2 * i, 2);
      out[i] = x;
    } else {
      std::memcpy(&out[i], base + 4 * i, 4);
    }
  }
  return out;
}

void expect_primitive(const tinygltf::Model& m, const tinygltf::Primitive& gp, const tg::Primitive& p,
                      const char* material) {
  EXPECT_EQ(accessor_count(m, gp.attributes.at("POSITION")), p.vertices.size());
  EXPECT_EQ(accessor_count(m, gp.attributes.at("NORMAL")), p.vertices.size());
  EXPECT_EQ(accessor_count(m, gp.indices), p.indices.size());
  EXPECT_EQ(m.materials.at(static_cast<size_t>(gp.material)).name, material);
  int want = p.vertices.size() > 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  EXPECT_EQ(m.accessors.at(static_cast<size_t>(gp.indices)).componentType, want);
  EXPECT_EQ(read_indices(m, gp), p.indices);
}

tg::Tree make(const std::string& species, uint64_t seed, int lods) {
  tg::Tree t;
  EXPECT_EQ(tg::generate(species, seed, 1.0, lods, t), tg::Error::None);
  return t;
}

}  // namespace

TEST(TreegenGlb, RoundTripCountsNodeNamesAndBytes) {
  TempDir dir;
  tg::Tree t = make("thesis-23k", 3, 3);
  std::string path = dir.file("tree.glb"), msg;
  ASSERT_EQ(tg::write_glb(t, path, &msg), tg::Error::None) << msg;
  EXPECT_EQ(dir.entries(), 1u) << "temp file left behind";
  tinygltf::Model m = load_glb(path);
  ASSERT_EQ(m.nodes.size(), 3u);
  ASSERT_EQ(m.scenes.size(), 1u);
  EXPECT_EQ(m.scenes[0].nodes.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const tinygltf::Node& n = m.nodes[k];
    EXPECT_EQ(n.name, "_LOD" + std::to_string(k));
    const tinygltf::Mesh& mesh = m.meshes.at(static_cast<size_t>(n.mesh));
    ASSERT_EQ(mesh.primitives.size(), 2u);
    expect_primitive(m, mesh.primitives[0], t.lods[k].wood, "wood");
    expect_primitive(m, mesh.primitives[1], t.lods[k].leaves, "leaves");
  }
  // Vertex bytes survive unchanged (interleaved position + normal, 24-byte stride).
  const tinygltf::Accessor& pos = m.accessors.at(static_cast<size_t>(m.meshes[0].primitives[1].attributes.at("POSITION")));
  const tinygltf::BufferView& view = m.bufferViews.at(static_cast<size_t>(pos.bufferView));
  EXPECT_EQ(view.byteStride, sizeof(tg::Vertex));
  EXPECT_EQ(std::memcmp(m.buffers[0].data.data() + view.byteOffset, t.lods[0].leaves.vertices.data(),
                        t.lods[0].leaves.vertices.size() * sizeof(tg::Vertex)),
            0);
  ASSERT_TRUE(m.scenes[0].extras.Has("bounds_radius"));
  EXPECT_NEAR(m.scenes[0].extras.Get("bounds_radius").GetNumberAsDouble(), t.bounds.radius, 1e-5);
  EXPECT_NEAR(m.scenes[0].extras.Get("bounds_height").GetNumberAsDouble(), t.bounds.height, 1e-5);
}

TEST(TreegenGlb, ThirtyTwoBitIndicesPastSixtyFiveThousandVertices) {
  // A hand-made tree whose leaf primitive has 70,000 vertices; wood stays small (16-bit).
  tg::Tree t = make("thesis-4k", 1, 1);
  tg::Primitive& leaves = t.lods[0].leaves;
  leaves.vertices.resize(70002, leaves.vertices[0]);
  leaves.indices.clear();
  for (uint32_t i = 0; i < 70002; ++i) leaves.indices.push_back(i);
  TempDir dir;
  std::string path = dir.file("big.glb"), msg;
  ASSERT_EQ(tg::write_glb(t, path, &msg), tg::Error::None) << msg;
  tinygltf::Model m = load_glb(path);
  ASSERT_EQ(m.meshes.size(), 1u);
  expect_primitive(m, m.meshes[0].primitives[0], t.lods[0].wood, "wood");
  expect_primitive(m, m.meshes[0].primitives[1], leaves, "leaves");
  EXPECT_EQ(m.accessors.at(static_cast<size_t>(m.meshes[0].primitives[1].indices)).componentType,
            TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
}

TEST(TreegenObj, WrittenWithAllVerticesAndFaces) {
  TempDir dir;
  tg::Tree t = make("conifer", 5, 2);
  std::string path = dir.file("tree.obj"), msg;
  ASSERT_EQ(tg::write_obj(t, path, &msg), tg::Error::None) << msg;
  std::ifstream in(path);
  std::string line;
  size_t v = 0, vn = 0, f = 0, objects = 0, max_index = 0;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) ++v;
    if (line.rfind("vn ", 0) == 0) ++vn;
    if (line.rfind("o ", 0) == 0) ++objects;
    if (line.rfind("f ", 0) == 0) {
      ++f;
      std::istringstream ss(line.substr(2));
      std::string corner;
      while (ss >> corner) max_index = std::max(max_index, static_cast<size_t>(std::stoul(corner)));
    }
  }
  const tg::Mesh& m = t.lods[0];
  EXPECT_EQ(objects, 2u);
  EXPECT_EQ(v, m.vertex_count());
  EXPECT_EQ(vn, m.vertex_count());
  EXPECT_EQ(f, m.triangles());
  EXPECT_EQ(max_index, m.vertex_count());  // 1-based, last leaf vertex used
}

TEST(TreegenWrite, UnwritablePathIsIoErrorWithReasonAndNoLeftovers) {
  tg::Tree t = make("thesis-4k", 1, 1);
  std::string msg;
  EXPECT_EQ(tg::write_glb(t, "/nonexistent-dir-treegen/x.glb", &msg), tg::Error::Io);
  EXPECT_NE(msg.find("/nonexistent-dir-treegen/x.glb"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos);
  EXPECT_EQ(tg::write_obj(t, "/nonexistent-dir-treegen/x.obj", nullptr), tg::Error::Io);
  TempDir dir;
  // Target is a directory: the rename fails, the temp file is removed.
  fs::create_directory(dir.file("sub.glb"));
  EXPECT_EQ(tg::write_glb(t, dir.file("sub.glb"), &msg), tg::Error::Io);
  EXPECT_EQ(dir.entries(), 1u);
  EXPECT_EQ(tg::write_glb(tg::Tree{}, dir.file("empty.glb"), &msg), tg::Error::EmptyTree);
  EXPECT_EQ(tg::write_obj(tg::Tree{}, dir.file("empty.obj"), &msg), tg::Error::EmptyTree);
}

TEST(TreegenWrite, ReplacesExistingFileWhole) {
  TempDir dir;
  std::string path = dir.file("t.obj");
  { std::ofstream(path) << "old content that is longer than nothing\n"; }
  tg::Tree t = make("thesis-4k", 2, 1);
  ASSERT_EQ(tg::write_obj(t, path, nullptr), tg::Error::None);
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("# canopy-treegen", 0), 0u) << first;
  EXPECT_EQ(dir.entries(), 1u);
}
