#include <cstdio>

#include <gestalt/io/pcd.hpp>
#include <gestalt/synth/scene.hpp>

int main() {
  const gestalt::LabeledFrame lf = gestalt::synth_frame(1);
  const auto cloud = gestalt::to_pcd_cloud(lf.frame, &lf.labels);
  const auto bytes = gestalt::serialize_pcd(cloud, gestalt::PcdEncoding::binary_compressed);
  const auto back = gestalt::parse_pcd(bytes.data(), bytes.size());
  std::printf("consumer: %zu valid points, round trip %s\n", lf.frame.valid_count(), back.data == cloud.data ? "ok" : "FAILED");
  return back.data == cloud.data ? 0 : 1;
}
