// Per-thread counts of one frame's work, summed into RenderStats after each parallel phase.
// Integer sums, so the totals do not depend on the thread count or the order of the tasks.
#pragma once

#include "renderer/raycaster.h"

#include <tbb/enumerable_thread_specific.h>

#include <cstdint>

namespace leapscope::detail {

struct Counters {
    int64_t raysInVolume = 0, samples = 0, shaded = 0, tests = 0, leaped = 0, skipped = 0,
            limited = 0, detectors = 0;
};

using ThreadCounters = tbb::enumerable_thread_specific<Counters>;

// Adds every thread's counts to the frame's statistics.
inline void addCounters(RenderStats& st, const ThreadCounters& local) {
    for (const Counters& k : local) {
        st.raysInVolume += k.raysInVolume;
        st.samplesInterpolated += k.samples;
        st.shadedSamples += k.shaded;
        st.emptyCellTests += k.tests;
        st.samplesLeaped += k.leaped;
        st.samplesSkippedByDetectors += k.skipped;
        st.raysLimited += k.limited;
        st.detectorRays += k.detectors;
    }
}

}  // namespace leapscope::detail
