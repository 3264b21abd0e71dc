// RigModel::from: the rig file (and a calibration) as the model a run measures with.
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig::engine {

RigModel RigModel::from(const RigDescription& rig,
                        const std::optional<CalibrationFile>& calibration, Nanoseconds readout) {
  RigModel model;
  model.sensor = calibration ? calibration->sensor : rig.sensor;
  model.nominal_sensor = rig.sensor;
  if (calibration)
    for (const auto& u : calibration->units) model.calibration_covariance.push_back(u.covariance);
  for (const auto& l : rig.leds.leds) {
    model.leds_world_mm.push_back(l.position_world_mm);
    model.led_survey_mm.push_back(l.survey_uncertainty_mm.value_or(rig.uncertainty.led_survey_mm));
  }
  model.uncertainty = rig.uncertainty;
  model.T_flange_body = rig.mount.value_or(solver::Rigid{});
  model.T_world_base = rig.base.value_or(solver::Rigid{});
  model.motion = stage_motion(rig);
  model.readout = readout;
  return model;
}

}  // namespace ypsrig::rig::engine
