// Built with -march=native: the normals and the whole segmenter compile and run.
#include <cstdio>

#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

int main() {
  const gestalt::LabeledFrame lf = gestalt::synth_frame(2);
  gestalt::DepthAdaptiveNormals normals;
  gestalt::NormalMap nm;
  normals.compute(lf.frame, nm);
  std::size_t valid = 0;
  for (auto v : nm.valid) valid += v != 0;
  std::printf("consumer_native: %zu normals of %zu valid points\n", valid, lf.frame.valid_count());
  return valid > lf.frame.valid_count() / 2 ? 0 : 1;
}
