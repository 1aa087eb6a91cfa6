// Helpers for *_gltest: reference-image comparison with self-explaining tolerances.
//
// expect_matches_reference(img, "name", tol) compares with tests/gl/references/name.png.
// On failure it writes tests/artifacts/gl/name.actual.png and name.diff.png (|a-b| x4).
// CANOPY_UPDATE_REFERENCES=1 (see tests/gl/update-references.sh) writes the reference instead:
// references change only deliberately.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "image/image.hpp"

namespace canopy::testing {

struct Tolerance {
  double max_mean_abs;  // mean per-channel difference allowed (0..255)
  double min_psnr_db;   // PSNR floor over the whole image
};

inline ::testing::AssertionResult matches_reference(const image::Image& actual,
                                                    const std::string& name, Tolerance tol) {
  namespace fs = std::filesystem;
  const fs::path ref = fs::path("tests/gl/references") / (name + ".png");
  std::string err;
  if (const char* u = std::getenv("CANOPY_UPDATE_REFERENCES"); u && std::string(u) == "1") {
    if (!image::write_image(actual, ref.string(), err)) return ::testing::AssertionFailure() << err;
    return ::testing::AssertionSuccess() << "reference written: " << ref;
  }
  image::Image expected;
  if (!image::read_image(ref.string(), expected, err))
    return ::testing::AssertionFailure() << err << " (run tests/gl/update-references.sh)";
  const image::Comparison c = image::compare(actual, expected);
  if (c.same_size && c.mean_abs <= tol.max_mean_abs && c.psnr_db >= tol.min_psnr_db)
    return ::testing::AssertionSuccess();
  const fs::path out = "tests/artifacts/gl";
  fs::create_directories(out);
  image::write_image(actual, (out / (name + ".actual.png")).string(), err);
  if (c.same_size) image::write_image(image::diff_image(actual, expected), (out / (name + ".diff.png")).string(), err);
  return ::testing::AssertionFailure()
         << name << ": mean abs " << c.mean_abs << " (max " << tol.max_mean_abs << "), PSNR "
         << c.psnr_db << " dB (min " << tol.min_psnr_db << "), same size " << c.same_size
         << "; wrote " << out.string() << "/" << name << ".actual.png and .diff.png";
}

}  // namespace canopy::testing
