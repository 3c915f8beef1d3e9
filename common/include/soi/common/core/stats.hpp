// Summary statistics for the figures the project reports. Thread-safe: free functions.
#pragma once

#include <vector>

namespace soi {

// The q-quantile (q in [0, 1]) by nearest rank: the sorted value at index round(q * (n - 1)),
// so Percentile(v, 0) is the minimum, Percentile(v, 1) the maximum, and every result is one of
// the values (no interpolation). 0 for no values; q outside [0, 1] is clamped.
double Percentile(std::vector<double> values, double q);

}  // namespace soi
