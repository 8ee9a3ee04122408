// Includes the kernel source named by SHEARJAM_LANES_KERNEL once per instruction set of
// core/lane_isa.hpp, each copy in its namespace lanes_sse2, lanes_avx2 or lanes_avx512 (whose
// `lanes` it uses) and under that set's #pragma GCC target; then undefines the macro. Included
// inside namespace shearjam::detail, once per kernel (no include guard):
//   #define SHEARJAM_LANES_KERNEL <shearjam/geometry/detail/ellipse_pair_lanes.ipp>
//   #include <shearjam/core/detail/each_lane_isa.ipp>
#if defined(SHEARJAM_LANES)
namespace lanes_sse2 {
#include SHEARJAM_LANES_KERNEL
}  // namespace lanes_sse2
#endif
#if defined(SHEARJAM_LANES_TARGETS)
#pragma GCC push_options
#pragma GCC target("avx2")
namespace lanes_avx2 {
#include SHEARJAM_LANES_KERNEL
}  // namespace lanes_avx2
#pragma GCC pop_options
#pragma GCC push_options
#pragma GCC target("avx512f")
namespace lanes_avx512 {
#include SHEARJAM_LANES_KERNEL
}  // namespace lanes_avx512
#pragma GCC pop_options
#endif
#undef SHEARJAM_LANES_KERNEL
