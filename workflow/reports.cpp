#include "workflow/reports.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace ishot::workflow {

using Json = nlohmann::ordered_json;  // keys in the order written, as a reader expects them

std::string capture_summary_json(const driver::CaptureSummary& s) {
  Json j;
  j["packets"] = {{"lidar", s.lidar_packets},
                  {"position", s.position_packets},
                  {"encoder", s.encoder_packets},
                  {"other", s.other_packets + s.pcap.non_udp},
                  {"malformed", s.malformed_packets + s.pcap.malformed + s.pcap.truncated}};
  j["sensor_model"] = std::string(to_string(s.model.model));
  j["product_id"] = s.product_id;
  j["product_id_agrees"] = s.model.product_id_agrees;
  j["model_reason"] = s.model.reason;
  j["return_mode"] = s.return_mode;
  j["rpm"] = s.rpm;
  j["rotations"] = s.rpm / 60.0 * s.duration_s();
  j["frames"] = s.frames;
  j["duration_s"] = s.duration_s();
  j["gaps"] = {{"lost_packets", s.lost_packets},
               {"gaps", s.gaps},
               {"reordered", s.reordered_dropped},
               {"duplicates", s.duplicates_dropped}};
  j["gprmc_valid"] = s.gprmc_valid;
  j["encoder"] = {{"accepted", s.encoder.accepted},
                  {"counts_per_rev", s.encoder_counts_per_rev},
                  {"mount_rotations", s.mount_rotations},
                  {"gaps", s.encoder.gaps},
                  {"missing_sequences", s.encoder.missing_sequences}};
  j["file_truncated"] = s.pcap.file_truncated;
  return j.dump();
}

std::string localize_result_json(const localizer::LocalizeResult& r) {
  const Eigen::Vector3d t = r.T_map_base.translation();
  const Eigen::Quaterniond q(r.T_map_base.linear());
  const localizer::Refusals& f = r.refused;
  const localizer::StageTimesMs& m = r.time_ms;
  Json j;
  j["success"] = r.success;
  j["status"] = localizer::to_string(r.status);
  j["pose"] = {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
  j["place_id"] = r.place_id;
  j["probability"] = r.probability;
  j["icp_residual"] = r.icp_residual_m2;
  j["icp_fitness"] = r.icp_fitness_m2;
  j["inlier_ratio"] = r.icp_inlier_ratio;
  j["weakest_constraint"] = r.icp_weakest_constraint;
  j["free_space_violation"] = r.free_space_violation;
  j["keypoints"] = r.keypoints;
  j["described"] = r.described;
  j["decided"] = r.decided;
  j["candidates_tried"] = r.candidates_tried;
  j["dense_fallback"] = r.dense_fallback;
  j["searched"] = r.searched;
  j["budget_exhausted"] = r.budget_exhausted;
  j["top_places"] = Json::array();
  for (int i = 0; i < r.top_place_count; ++i) {
    j["top_places"].push_back(
        {{"place_id", r.top_places[i].place_id}, {"probability", r.top_places[i].probability}});
  }
  j["refused"] = {
      {"no_start", f.no_start}, {"probe", f.probe},           {"icp", f.icp},
      {"residual", f.residual}, {"degenerate", f.degenerate}, {"free_space", f.free_space}};
  j["time_ms"] = {{"prepare", m.prepare}, {"describe", m.describe}, {"match", m.match},
                  {"vote", m.vote},       {"verify", m.verify},     {"icp", m.icp},
                  {"total", m.total}};
  return j.dump();
}

KeypointSpread keypoint_spread(const localizer::PlaceDbView& v) {
  KeypointSpread s;
  if (v.place_count() == 0) return s;
  s.min = std::numeric_limits<uint64_t>::max();
  for (std::size_t p = 0; p < v.place_count(); ++p) {
    s.min = std::min(s.min, v.keypoint_count(p));
    s.max = std::max(s.max, v.keypoint_count(p));
  }
  s.mean = static_cast<double>(v.keypoint_count()) / static_cast<double>(v.place_count());
  return s;
}

std::string place_db_json(const localizer::MappedPlaceDb& db, const std::string& path) {
  const localizer::PlaceDbView& v = db.view();
  const KeypointSpread k = keypoint_spread(v);
  Json j;
  j["file"] = path;
  j["file_size"] = db.file_size();
  j["format_version"] = db.format_version();
  j["places"] = v.place_count();
  j["keypoints"] = v.keypoint_count();
  j["keypoints_per_place"] = {
      {"min", k.min}, {"max", k.max}, {"mean", std::round(k.mean * 1e3) / 1e3}};
  j["voxels"] = v.voxel_count();
  j["descriptors"] = Json::array();
  for (const localizer::DescriptorSectionView& s : v.descriptors) {
    j["descriptors"].push_back({{"name", std::string(s.name)},
                                {"dims", s.dims},
                                {"rows", s.rows()},
                                {"ok_rows", s.count_ok()}});
  }
  j["metadata"] = Json::object();
  for (const auto& [key, value] : v.metadata) j["metadata"][key] = value;
  j["checksums"] = "ok";  // MappedPlaceDb verified every section when it opened the file
  j["sections"] = Json::array();
  for (const localizer::PlaceDbSectionInfo& s : db.sections()) {
    char crc[16];
    std::snprintf(crc, sizeof(crc), "0x%08X", s.crc32c);
    j["sections"].push_back({{"name", s.name},
                             {"type", s.type},
                             {"width", s.width},
                             {"offset", s.offset},
                             {"size", s.size},
                             {"count", s.count},
                             {"crc32c", crc}});
  }
  return j.dump();
}

}  // namespace ishot::workflow
