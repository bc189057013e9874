#include "trace/verify.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wbvh {
namespace {

// Roundings on the longest path of either tracer's distance computation (see
// float_error_in_t); a few more than the device kernel's, for Embree's order.
constexpr int kRoundings = 16;

// The largest difference of the device's and Embree's distance t along `ray`
// that rounding alone explains, for a hit at distance t on a triangle with
// normal ng. Both compute t = ((v0 - o) . n) / (d . n) in float, the device
// from its stable normal (shaders/trace/traversal.glsl), Embree's Pluecker
// test from its own; each operand is built from coordinate differences of
// the magnitude of the origin and the hit point, at most |o| + t|d| (assuming
// the hit triangle's vertices are of the scale of its hit points, not a
// triangle hit far from all its corners). Each of about k roundings errs by at
// most u = 2^-24 relative, so the numerator errs by at most
// gamma(k) (|o| + t|d|) |n| with gamma(k) = k u / (1 - k u) (Higham, Accuracy
// and Stability of Numerical Algorithms, ch. 3); dividing by
// d . n = |d| |n| cos(theta) turns that into gamma(k) (|o| + t|d|) /
// (|d| cos(theta)) in t, so rays that graze the triangle carry more. Each
// tracer errs independently: the difference may be twice that.
double float_error_in_t(const gpu::Ray& ray, double t, double ngx, double ngy, double ngz) {
  constexpr double u = 0x1p-24;
  constexpr double gamma = kRoundings * u / (1 - kRoundings * u);
  const double d = std::sqrt(double(ray.dx) * ray.dx + double(ray.dy) * ray.dy + double(ray.dz) * ray.dz);
  const double o = std::sqrt(double(ray.ox) * ray.ox + double(ray.oy) * ray.oy + double(ray.oz) * ray.oz);
  const double ng = std::sqrt(ngx * ngx + ngy * ngy + ngz * ngz);
  double cos_theta = std::abs(ray.dx * ngx + ray.dy * ngy + ray.dz * ngz) / (d * ng);
  if (!(cos_theta > 0)) cos_theta = 1;  // no usable normal (Embree never reports a hit parallel to it)
  return 2 * gamma * (o + std::abs(t) * d) / (d * cos_theta);
}

}  // namespace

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
      const double difference = std::abs(double(d.t) - te);
      const double error = scale > 0 ? difference / scale : 0.0;
      const RTCHit& h = embree[i].hit;
      agree = difference <= tolerance * scale + float_error_in_t(rays[i], scale, h.Ng_x, h.Ng_y, h.Ng_z);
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
