#pragma once
// PCL's supervoxel + LCCP segmentation (PCL tutorial settings) as a peer: frame in, label image
// out. Only built when PCL is found; the library never uses PCL.
#include <map>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"

namespace gestalt::bench {

struct LccpPeer {
  float voxel_resolution = 0.0075f, seed_resolution = 0.03f;
  float color_importance = 0.0f, spatial_importance = 1.0f, normal_importance = 4.0f;
  float concavity_tolerance = 10.0f, smoothness_threshold = 0.1f;

  /// Segments the valid points of f; labels 0 for invalid pixels, segment + 1 elsewhere.
  LabelImage segment(const RgbdFrame& f) const {
    using PointT = pcl::PointXYZRGBA;
    auto cloud = pcl::make_shared<pcl::PointCloud<PointT>>();
    std::vector<std::size_t> pixel;
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (!f.valid(i)) continue;
      PointT p;
      const auto q = f.point(i);
      p.x = q.x(); p.y = q.y(); p.z = q.z();
      const Rgb8 c = f.color(i);
      p.r = c.r; p.g = c.g; p.b = c.b; p.a = 255;
      cloud->push_back(p);
      pixel.push_back(i);
    }
    LabelImage out(f.width(), f.height(), 0);
    if (cloud->empty()) return out;
    pcl::SupervoxelClustering<PointT> super(voxel_resolution, seed_resolution);
    super.setUseSingleCameraTransform(false);
    super.setInputCloud(cloud);
    super.setColorImportance(color_importance);
    super.setSpatialImportance(spatial_importance);
    super.setNormalImportance(normal_importance);
    std::map<std::uint32_t, pcl::Supervoxel<PointT>::Ptr> clusters;
    super.extract(clusters);
    std::multimap<std::uint32_t, std::uint32_t> adjacency;
    super.getSupervoxelAdjacency(adjacency);
    pcl::LCCPSegmentation<PointT> lccp;
    lccp.setConcavityToleranceThreshold(concavity_tolerance);
    lccp.setSanityCheck(true);
    lccp.setSmoothnessCheck(true, voxel_resolution, seed_resolution, smoothness_threshold);
    lccp.setKFactor(0);
    lccp.setInputSupervoxels(clusters, adjacency);
    lccp.setMinSegmentSize(0);
    lccp.segment();
    pcl::PointCloud<pcl::PointXYZL>::Ptr labeled = super.getLabeledCloud();
    lccp.relabelCloud(*labeled);
    for (std::size_t k = 0; k < labeled->size() && k < pixel.size(); ++k) out[pixel[k]] = (*labeled)[k].label + 1;
    return out;
  }
};

}  // namespace gestalt::bench
