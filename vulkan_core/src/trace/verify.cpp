#include "trace/verify.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wbvh {

void HitAgreement::add(const HitAgreement& other) {
  rays += other.rays;
  disagreements += other.disagreements;
  id_ties += other.id_ties;
  max_relative_error = std::max(max_relative_error, other.max_relative_error);
  if (first_disagreement.empty()) first_disagreement = other.first_disagreement;
}

HitAgreement compare_hits(std::span<const gpu::Ray> rays, std::span<const gpu::Hit> device,
                          std::span<const RTCRayHit> embree, std::span<const std::uint32_t> triangle_ids,
                          double tolerance, const std::string& what) {
  HitAgreement a;
  a.rays = device.size();
  for (std::size_t i = 0; i < device.size(); ++i) {
    const gpu::Hit& d = device[i];
    const bool device_hit = d.triangle != gpu::kInvalidIndex;
    const bool embree_hit = embree[i].hit.geomID != RTC_INVALID_GEOMETRY_ID;
    const double te = embree[i].ray.tfar;
    bool agree = device_hit == embree_hit;
    if (agree && device_hit) {
      const double scale = std::max(std::abs(te), std::abs(double(d.t)));
      const double error = scale > 0 ? std::abs(double(d.t) - te) / scale : 0.0;
      agree = error <= tolerance;
      if (agree) {
        a.max_relative_error = std::max(a.max_relative_error, error);
        if (triangle_ids[d.triangle] != embree[i].hit.primID) ++a.id_ties;
      }
    }
    if (agree) continue;
    ++a.disagreements;
    if (a.first_disagreement.empty()) {
      const gpu::Ray& r = rays[i];
      std::ostringstream s;
      s.precision(9);
      s << what << " ray " << i << " (origin " << r.ox << " " << r.oy << " " << r.oz << ", direction " << r.dx << " "
        << r.dy << " " << r.dz << "): device ";
      if (device_hit) s << "t=" << d.t << " triangle " << triangle_ids[d.triangle];
      else s << "miss";
      s << ", Embree ";
      if (embree_hit) s << "t=" << te << " triangle " << embree[i].hit.primID;
      else s << "miss";
      a.first_disagreement = s.str();
    }
  }
  return a;
}

}  // namespace wbvh
