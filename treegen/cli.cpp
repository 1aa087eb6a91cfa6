// canopy-treegen: generate one tree, print its stats and/or write it as .glb or .obj.
#include "treegen/treegen.hpp"

#include <nlohmann/json.hpp>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>

namespace {

namespace tg = canopy::treegen;

enum class Exit : int { Ok = 0, Internal = 1, Usage = 2, Io = 3 };

constexpr const char* kHelp =
    "usage: canopy-treegen --species NAME [--seed N] [--detail D] [--lods N] [--out FILE.glb|FILE.obj]\n"
    "                      [--stats]\n"
    "Generates one seeded procedural tree (same inputs -> same mesh bytes on any machine).\n"
    "  --species NAME  preset: SPECIES\n"
    "  --seed N        unsigned 64-bit integer (default 1)\n"
    "  --detail D      meshing detail in [0,1] (default 1); the skeleton does not change\n"
    "  --lods N        LODs in the .glb, detail D, D/2, D/4, ... (1..8, default 3)\n"
    "  --out FILE      write .glb (nodes _LOD0.._LODn) or .obj (LOD0), atomically\n"
    "  --stats         print one JSON object (default when --out is not given)\n"
    "  --help          this text\n"
    "exit codes: 0 ok, 2 usage (bad or missing arguments), 3 io (output not writable)\n";

struct Options {
  std::string species;
  uint64_t seed = 1;
  double detail = 1.0;
  int lods = 3;
  std::string out;
  bool stats = false;
  bool help = false;
};

std::string species_list() {
  std::string s;
  for (const std::string& n : tg::species_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// Failures are thrown and turned into the exit code in main(), so parse() also runs in-process
// (tests/fuzz/treegen_cli_fuzz.cpp includes this file with CANOPY_TREEGEN_CLI_NO_MAIN).
struct Failure {
  Exit code;
  std::string message;
};

[[noreturn]] void fail(Exit code, const std::string& msg) { throw Failure{code, msg}; }

template <class T>
std::optional<T> parse_number(std::string_view s) {
  T v{};
  if (s.empty() || s.front() == '+' || s.front() == '-' || std::isspace(static_cast<unsigned char>(s.front())))
    return std::nullopt;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string_view need_value(int argc, char** argv, int& i) {
  std::string flag = argv[i];
  if (i + 1 >= argc) fail(Exit::Usage, "missing value for " + flag);
  return argv[++i];
}

void parse_flag(int argc, char** argv, int& i, Options& o) {
  std::string_view a = argv[i];
  if (a == "--help" || a == "-h") {
    o.help = true;
  } else if (a == "--stats") {
    o.stats = true;
  } else if (a == "--species") {
    o.species = need_value(argc, argv, i);
  } else if (a == "--out") {
    o.out = need_value(argc, argv, i);
    if (o.out.empty()) fail(Exit::Usage, "--out needs a file name");
  } else if (a == "--seed") {
    std::string_view v = need_value(argc, argv, i);
    auto n = parse_number<uint64_t>(v);
    if (!n) fail(Exit::Usage, "--seed must be an unsigned integer, got '" + std::string(v) + "'");
    o.seed = *n;
  } else if (a == "--detail") {
    std::string_view v = need_value(argc, argv, i);
    auto d = parse_number<double>(v);
    if (!d || !std::isfinite(*d)) fail(Exit::Usage, "--detail must be a number in [0,1], got '" + std::string(v) + "'");
    o.detail = *d;
  } else if (a == "--lods") {
    std::string_view v = need_value(argc, argv, i);
    auto n = parse_number<int>(v);
    if (!n || *n < 1 || *n > tg::kMaxLods) fail(Exit::Usage, "--lods must be an integer in [1,8], got '" + std::string(v) + "'");
    o.lods = *n;
  } else {
    fail(Exit::Usage, "unknown argument '" + std::string(a) + "' (try --help)");
  }
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) parse_flag(argc, argv, i, o);
  if (o.help) return o;
  if (o.species.empty()) fail(Exit::Usage, "missing --species (one of: " + species_list() + ")");
  if (!(o.detail >= 0.0 && o.detail <= 1.0)) fail(Exit::Usage, "--detail must be in [0,1]");
  return o;
}

bool ends_with(const std::string& s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t k = 0; k < suffix.size(); ++k)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + k])) != suffix[k]) return false;
  return true;
}

double round4(float x) { return std::round(static_cast<double>(x) * 1e4) / 1e4; }

void print_stats(const Options& o, const tg::Tree& t) {
  const tg::Mesh& m = t.lods[0];
  char hash[17];
  std::snprintf(hash, sizeof(hash), "%016llx", static_cast<unsigned long long>(m.hash()));
  nlohmann::ordered_json j = {
      {"species", t.species},   {"seed", t.seed},           {"detail", o.detail},
      {"triangles", m.triangles()}, {"vertices", m.vertex_count()}, {"components", t.components},
      {"bounds", {{"radius", round4(t.bounds.radius)}, {"height", round4(t.bounds.height)}}},
      {"hash", hash}};
  std::printf("%s\n", j.dump().c_str());
}

void write_out(const Options& o, const tg::Tree& t) {
  std::string msg;
  tg::Error e = ends_with(o.out, ".glb") ? tg::write_glb(t, o.out, &msg) : tg::write_obj(t, o.out, &msg);
  if (e == tg::Error::Io) fail(Exit::Io, msg);
  if (e != tg::Error::None) fail(Exit::Internal, tg::error_message(e));
}

int run(int argc, char** argv) {
  Options o = parse(argc, argv);
  if (o.help) {
    std::string help = kHelp;
    help.replace(help.find("SPECIES"), 7, species_list());
    std::fputs(help.c_str(), stdout);
    return 0;
  }
  if (!o.out.empty() && !ends_with(o.out, ".glb") && !ends_with(o.out, ".obj"))
    fail(Exit::Usage, "--out must end in .glb or .obj, got '" + o.out + "'");
  tg::Tree tree;
  tg::Error e = tg::generate(o.species, o.seed, o.detail, o.lods, tree);
  if (e == tg::Error::UnknownSpecies)
    fail(Exit::Usage, "unknown species '" + o.species + "' (one of: " + species_list() + ")");
  if (e != tg::Error::None) fail(Exit::Usage, tg::error_message(e));
  if (!o.out.empty()) write_out(o, tree);
  if (o.stats || o.out.empty()) print_stats(o, tree);
  return 0;
}

}  // namespace

#ifndef CANOPY_TREEGEN_CLI_NO_MAIN
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Failure& f) {
    std::fprintf(stderr, "canopy-treegen: %s\n", f.message.c_str());
    return static_cast<int>(f.code);
  }
}
#endif
