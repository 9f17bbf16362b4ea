// The figures of `rover_lab eval roaming-acquisition`: the cache's record against eq. 3.27, the
// rates over seeds, the JSON.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "rover_server/lab/roaming_acquisition_eval.h"

namespace rover {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::string JsonNumber(double value, const char* format) {
  if (!std::isfinite(value)) return "null";
  char text[32];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out + "\"";
}

}  // namespace

CacheCheck CheckCacheSignatures(const proto::SampleCacheRecord& record, const proto::InterestOptions& interest) {
  CacheCheck check;
  check.samples = record.samples_size();
  double used_m3 = 0.0;
  check.min_distance = std::numeric_limits<double>::infinity();
  check.min_margin = std::numeric_limits<double>::infinity();
  char text[200];
  for (int j = 0; j < record.samples_size(); ++j) {
    const proto::CachedSampleRecord& b = record.samples(j);
    const double fill = record.volume_m3() > 0.0 ? std::clamp(used_m3 / record.volume_m3(), 0.0, 1.0) : 0.0;
    const double allowed = interest.threshold() * interest.expected_difference() * std::exp(interest.beta() * fill);
    double nearest = std::numeric_limits<double>::infinity();
    int nearest_i = -1;
    for (int i = 0; i < j; ++i) {
      const proto::CachedSampleRecord& a = record.samples(i);
      const double d = std::sqrt((a.h() - b.h()) * (a.h() - b.h()) + (a.v() - b.v()) * (a.v() - b.v()) +
                                 (a.d() - b.d()) * (a.d() - b.d()));
      if (d < nearest) {
        nearest = d;
        nearest_i = i;
      }
    }
    if (nearest_i >= 0) {
      check.min_distance = std::min(check.min_distance, nearest);
      check.min_margin = std::min(check.min_margin, nearest / allowed);
      // A hair of rounding below the bound is the interest's own arithmetic, not a second sample.
      if (nearest < allowed * (1.0 - 1e-9)) {
        ++check.violations;
        std::snprintf(text, sizeof(text),
                      "sample %u lies %.4f from sample %u in (H,V,D), under the %.4f eq. 3.27 allows at %.0f%% full; ",
                      b.sample_id(), nearest, record.samples(nearest_i).sample_id(), allowed, 100.0 * fill);
        check.why += text;
      }
    }
    used_m3 += b.bulk_volume_m3();
  }
  if (!std::isfinite(check.min_distance)) check.min_distance = 0.0;
  if (!std::isfinite(check.min_margin)) check.min_margin = 0.0;
  return check;
}

RoamingAcquisitionSummary SummarizeRoamingAcquisition(const std::vector<RoamingAcquisitionRun>& runs) {
  RoamingAcquisitionSummary s;
  std::vector<double> cycle_ms, times_ms;
  for (const RoamingAcquisitionRun& r : runs) {
    ++s.runs;
    s.steps += r.steps;
    s.collisions += r.collisions;
    s.faults += r.faults;
    s.acquired += r.acquired;
    s.acquired_true += r.acquired_true;
    s.attempts += r.attempts;
    s.successes += r.successes;
    s.skipped_interesting += r.skipped_interesting;
    s.cache_violations += r.cache.violations;
    s.mean_cache_fill += r.cache_fill;
    s.estimate_max_m = std::max(s.estimate_max_m, r.estimate_max_m);
    s.oscillation_locks += r.oscillation_locks;
    cycle_ms.push_back(r.cycle_ms_median);
    const SegmentationEvalResult& t = r.table_4_2;
    s.table_4_2.images += t.images;
    s.table_4_2.correct_sample += t.correct_sample;
    s.table_4_2.correct_no_sample += t.correct_no_sample;
    s.table_4_2.questionable += t.questionable;
    s.table_4_2.false_positive += t.false_positive;
    s.table_4_2.false_negative += t.false_negative;
    s.table_4_2.images_with_sample += t.images_with_sample;
    s.table_4_2.centroid_errors_m.insert(s.table_4_2.centroid_errors_m.end(), t.centroid_errors_m.begin(),
                                         t.centroid_errors_m.end());
    times_ms.push_back(t.median_time_ms);
  }
  if (s.runs > 0) s.mean_cache_fill /= s.runs;
  s.success_rate = s.attempts > 0 ? static_cast<double>(s.successes) / s.attempts : 1.0;
  s.cycle_ms_median = Median(cycle_ms);
  s.table_4_2.centroid_error_median_m =
      s.table_4_2.centroid_errors_m.empty() ? std::nan("") : Median(s.table_4_2.centroid_errors_m);
  s.table_4_2.median_time_ms = Median(times_ms);
  return s;
}

std::string RoamingAcquisitionJson(const RoamingAcquisitionRun& r) {
  char text[1024];
  std::snprintf(text, sizeof(text),
                "{\"seed\": %llu, \"steps\": %d, \"collisions\": %d, \"faults\": %d, \"end\": %s, "
                "\"acquired\": %d, \"acquired_true\": %d, \"attempts\": %d, \"successes\": %d, \"cache_fill\": %s, "
                "\"skipped_interesting\": %d, \"left_uninteresting\": %d, "
                "\"cache_check\": {\"samples\": %d, \"violations\": %d, \"min_distance\": %s, \"min_margin\": %s}, "
                "\"distance_m\": %s, \"oscillation_locks\": %d, \"estimate_max_m\": %s, \"estimate_final_m\": %s, \"cycle_ms_median\": %s, "
                "\"table_4_2\": ",
                static_cast<unsigned long long>(r.seed), r.steps, r.collisions, r.faults,
                JsonString(r.end).c_str(), r.acquired, r.acquired_true, r.attempts, r.successes,
                JsonNumber(r.cache_fill, "%.4f").c_str(), r.skipped_interesting, r.left_uninteresting, r.cache.samples,
                r.cache.violations, JsonNumber(r.cache.min_distance, "%.4f").c_str(),
                JsonNumber(r.cache.min_margin, "%.4f").c_str(), JsonNumber(r.distance_m, "%.3f").c_str(), r.oscillation_locks,
                JsonNumber(r.estimate_max_m, "%.3f").c_str(), JsonNumber(r.estimate_final_m, "%.3f").c_str(),
                JsonNumber(r.cycle_ms_median, "%.2f").c_str());
  return text + SegmentationResultJson(r.table_4_2) + "}";
}

std::string RoamingAcquisitionSummaryJson(const RoamingAcquisitionSummary& s) {
  char text[1024];
  std::snprintf(text, sizeof(text),
                "{\"runs\": %d, \"steps\": %d, \"collisions\": %d, \"faults\": %d, \"acquired\": %d, "
                "\"acquired_true\": %d, \"attempts\": %d, \"successes\": %d, \"success_rate\": %s, "
                "\"mean_cache_fill\": %s, \"skipped_interesting\": %d, \"cache_violations\": %d, "
                "\"oscillation_locks\": %d, \"estimate_max_m\": %s, \"cycle_ms_median\": %s, \"table_4_2\": ",
                s.runs, s.steps, s.collisions, s.faults, s.acquired, s.acquired_true, s.attempts, s.successes,
                JsonNumber(s.success_rate, "%.4f").c_str(), JsonNumber(s.mean_cache_fill, "%.4f").c_str(),
                s.skipped_interesting, s.cache_violations, s.oscillation_locks, JsonNumber(s.estimate_max_m, "%.3f").c_str(), JsonNumber(s.cycle_ms_median, "%.2f").c_str());
  return text + SegmentationResultJson(s.table_4_2) + "}";
}

}  // namespace rover
