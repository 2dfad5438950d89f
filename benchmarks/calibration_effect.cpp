// What `gestalt calibrate`'s suggestion does to segmentation on a noisier sensor, on synthetic
// scenes (docs/parameters.md): for each noise scale the meter measures four bare-table frames of
// the synthetic sensor, then twenty scenes with objects are segmented with the defaults and with
// the suggestion applied (apply_suggestion). The scenes are kept apart from those any figure
// of docs/results.md is measured on (seeds 501-504 and 700-719).
//   calibration_effect [OUT.json] [MODEL_DIR]
#include <cstdio>
#include <string>

#include "gestalt/eval/objects.hpp"
#include "gestalt/eval/sensor_noise.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/synth/scene.hpp"

int main(int argc, char** argv) try {
  using namespace gestalt;
  const std::string model = argc > 2 ? argv[2] : GESTALT_SOURCE_DIR "/models/structural";
  std::string json = "[";
  std::printf("noise  measured rho  scale   variant     P %%    R %%   overlap F  F>=.75  spurious\n");
  for (double noise : {1.0, 1.5, 2.0, 3.0}) {
    SensorNoiseMeter meter;
    for (std::uint64_t s = 1; s <= 4; ++s) {
      SynthParams p;
      p.min_objects = p.max_objects = 0;
      p.noise_scale = noise;
      p.camera_distance = 0.6 + 0.3 * double(s);
      meter.add(synth_frame(500 + s, p).frame);
    }
    const SensorSuggestion sug = suggest_parameters(meter.profile());
    for (int variant = 0; variant < 2; ++variant) {
      Segmenter<> seg;
      load_model_folder(seg, model);
      if (variant == 1) apply_suggestion(sug, seg);
      Segmenter<>::Workspace ws;
      ObjectScores total;
      for (std::uint64_t s = 0; s < 20; ++s) {
        SynthParams p;
        p.noise_scale = noise;
        const LabeledFrame lf = synth_frame(700 + s, p);
        total += score_objects(seg.segment(lf.frame, ws).labels, lf.labels);
      }
      const char* name = variant ? "suggested" : "defaults";
      std::printf("%5.1f  %12.3f  %5.3f   %-9s %6.2f %6.2f %10.3f %7.3f %9.0f\n", noise, sug.measured_ratio, sug.noise_ratio, name,
                  100 * total.precision(), 100 * total.recall(), total.mean(total.overlap_f), total.share_f75(), total.spurious);
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "%s{\"noise_scale\": %g, \"measured_ratio\": %.4f, \"scale\": %.4f, \"variant\": \"%s\", \"precision\": %.4f, "
                    "\"recall\": %.4f, \"overlap_f\": %.4f, \"share_f75\": %.4f, \"spurious\": %.0f}",
                    json.size() > 1 ? ", " : "", noise, sug.measured_ratio, sug.noise_ratio, name, total.precision(), total.recall(),
                    total.mean(total.overlap_f), total.share_f75(), total.spurious);
      json += buf;
    }
  }
  if (argc > 1) detail::write_text_file(argv[1], json + "]\n");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "calibration_effect: %s\n", e.what());
  return 1;
}
