// canopy-treegen-bench: generation time per preset at detail 1 (skeleton + one LOD), and with
// three LODs. Target: <= 5 ms for a 25k-triangle tree.
#include "treegen/treegen.hpp"

#include <benchmark/benchmark.h>

namespace {

void BM_Generate(benchmark::State& state, const std::string& species, int lods) {
  uint64_t seed = 1;
  size_t triangles = 0;
  for (auto _ : state) {
    canopy::treegen::Tree tree;
    if (canopy::treegen::generate(species, seed++, 1.0, lods, tree) != canopy::treegen::Error::None) {
      state.SkipWithError("generate failed");
      return;
    }
    triangles = tree.lods[0].triangles();
    benchmark::DoNotOptimize(tree.lods.data());
  }
  state.counters["triangles"] = static_cast<double>(triangles);
}

void register_all() {
  for (const std::string& s : canopy::treegen::species_names()) {
    benchmark::RegisterBenchmark(("generate/" + s + "/lods1").c_str(), BM_Generate, s, 1)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("generate/" + s + "/lods3").c_str(), BM_Generate, s, 3)
        ->Unit(benchmark::kMillisecond);
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
