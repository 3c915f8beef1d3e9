#include "soi/host/sea/predictor.hpp"

#include "soi/host/sea/codec.hpp"

namespace soi::sea {

const char* PredictorKindName(PredictorKind kind) {
  switch (kind) {
    case PredictorKind::kDifferencing: return "differencing";
    case PredictorKind::kProxyWarp: return "proxy-warp";
  }
  return "unknown";
}

Status DifferencingPredictor::Predict(const image::Image& source, const View&, const View&,
                                      const ProxyOffset&, image::Image* out) const {
  *out = source;
  return Status::Ok();
}

Result<ProxyOffset> OptimizeOffset(const Predictor& predictor, const image::Image& source,
                                   const View& source_view, const image::Image& target,
                                   const View& target_view, const OffsetSearchOptions& options,
                                   double* energy_before, double* energy_after) {
  ProxyOffset best;
  image::Image pred;
  auto energy = [&](const ProxyOffset& o) -> Result<double> {
    SOI_RETURN_IF_ERROR(predictor.Predict(source, source_view, target_view, o, &pred));
    return ResidualEnergy(target, pred, options.energy_step);
  };
  SOI_ASSIGN_OR_RETURN(double e_best, energy(best));
  if (energy_before) *energy_before = e_best;
  if (predictor.uses_offsets()) {
    double steps[6];
    for (int k = 0; k < 6; ++k) steps[k] = k < 3 ? options.translation_step : options.rotation_step;
    for (int round = 0; round < options.rounds; ++round) {
      bool improved = true;
      for (int pass = 0; improved && pass < 8; ++pass) {
        improved = false;
        for (int k = 0; k < 6; ++k) {
          for (double sign : {1.0, -1.0}) {
            ProxyOffset trial = best;
            trial.v[static_cast<std::size_t>(k)] += static_cast<float>(sign * steps[k]);
            SOI_ASSIGN_OR_RETURN(double e, energy(trial));
            if (e < e_best) {
              e_best = e;
              best = trial;
              improved = true;
              break;
            }
          }
        }
      }
      for (double& s : steps) s *= 0.5;
    }
  }
  if (energy_after) *energy_after = e_best;
  return best;
}

}  // namespace soi::sea
