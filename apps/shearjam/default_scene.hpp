// The embedded default scene of `shearjam run` (README's main command): the paper's alpha = 3
// ellipses between ellipse walls, scaled down to finish in minutes on two cores.
#pragma once

namespace shearjam::app {

inline constexpr const char* default_scene_ini = R"(# shearjam embedded default scene
shape = ellipse
aspect_ratio = 3
wall_shape = same
particles = 120
phi = 0.86
stiffness = 1000
control = stress
sigma = auto
shear_rate = 0.003
integrator = auto
strain_before_reversal = 3
strain_after_reversal = 2
reversals = 1
realizations = 2
seed = 1
)";

}  // namespace shearjam::app
