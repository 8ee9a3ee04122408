// The state vector: a flat std::vector<double> (Boost.Odeint's simplest state type).
//
//   [x_0, y_0, theta_0, x_1, y_1, theta_1, ..., x_{N-1}, y_{N-1}, theta_{N-1}, (x_top, y_top)]
//
// x is not wrapped into the periodic box (the host takes minimum images), so a neighbour-list
// rebuild never changes the state and never invalidates a stepper's cached derivative. The two
// wall entries exist only for boundaries with walls: the top wall's reference point; the bottom
// wall is fixed at (0, 0), so y_top = H.
#pragma once

#include <cstddef>
#include <vector>

namespace shearjam {

using state_type = std::vector<double>;

inline constexpr std::size_t dofs_per_particle = 3;

}  // namespace shearjam
