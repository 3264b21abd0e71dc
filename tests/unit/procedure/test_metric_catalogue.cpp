// The metric catalogue: the one table of metric keys, units and step kinds
// that the loader validates against and the engine samples by Metric.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::procedure {
namespace {

TEST(MetricCatalogue, EveryMetricHasOneUniqueKeyThatFindsItBack) {
  ASSERT_EQ(metric_catalogue().size(), kMetricCount);
  std::set<std::string> keys;
  for (std::size_t i = 0; i < kMetricCount; ++i) {
    const Metric m = static_cast<Metric>(i);
    const MetricInfo& info = metric_info(m);
    EXPECT_EQ(info.id, m) << info.key;
    EXPECT_TRUE(keys.insert(info.key).second) << "duplicate key " << info.key;
    const MetricInfo* found = find_metric(info.key);
    ASSERT_NE(found, nullptr) << info.key;
    EXPECT_EQ(found->id, m) << info.key;
    EXPECT_NE(info.steps, 0u) << info.key << " is produced by no step kind";
  }
  EXPECT_EQ(find_metric("no_such_metric"), nullptr);
}

TEST(MetricCatalogue, TheLoaderTakesUnitAndStepKindsFromTheTable) {
  const auto p = load_procedure_string(
      "procedure: t\nversion: 1\nmain:\n"
      "  - check: {name: c, limits: {peak_snr: {min: 5}}}\n",
      "t.yaml");
  const auto& spec = std::get<CheckStep>(p.main.at(0).body).measurements.at(0);
  EXPECT_EQ(spec.metric, metric_info(Metric::kPeakSnr).key);
  EXPECT_EQ(spec.unit, metric_info(Metric::kPeakSnr).unit);
  EXPECT_EQ(spec.stat, metric_info(Metric::kPeakSnr).default_stat);
  // A measure step does not produce peak_snr (the table's step mask).
  EXPECT_THROW(load_procedure_string("procedure: t\nversion: 1\nmain:\n"
                                     "  - measure: {poses: {list: [[0, 0, 60, 0]]}, "
                                     "limits: {peak_snr: {min: 5}}}\n",
                                     "t.yaml"),
               ConfigError);
}

}  // namespace
}  // namespace ypsrig::rig::procedure
