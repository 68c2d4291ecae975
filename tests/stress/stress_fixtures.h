// Shared by the renderer stress tests: the small map size, the 1e6-sun map the mesh, camera and
// material cases render under, and the check every render must pass.
#pragma once

#include "bench/stress_cases.h"

#include <gtest/gtest.h>

#include <string>

namespace lsf::stress::fixtures {

inline constexpr int kW = 32, kH = 16;  // the stressed HDRIs
inline constexpr int kSize = 12;        // image side

inline const EnvMap& sun_env() {
    static const EnvMap env(sun_sky_image(kW, kH, 1e6f));
    return env;
}

// Finite, nothing dropped or zeroed, and (runtime) render(k x HDRI) = k x render(HDRI).
inline void expect_clean(const RenderCheck& c, const std::string& what) {
    EXPECT_TRUE(c.finite) << what;
    EXPECT_EQ(c.nonfinite_samples, 0) << what;
    EXPECT_LE(c.scale_error_ratio, 1.0)
        << what << ": render(k x HDRI) vs k x render(HDRI), k = " << c.scale_k;
}

}  // namespace lsf::stress::fixtures
