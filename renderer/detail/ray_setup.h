// The rays of one frame, in the volume's index space, set up one at a time or kRayW at a time.
//
// Every ray samples the lattice t_j = j * dt (mm from the eye, or from the image plane in
// orthographic projection). Ray::position() is the only place a sample position is computed, so
// every leap mode and every phase of a frame computes bit-identical positions for the same
// index; the several-at-a-time set-up does the scalar set-up's double operations in the same
// order, lane by lane, so its rays are bit-identical too (debug builds check every one).
#pragma once

#include "renderer/camera.h"
#include "renderer/raycaster.h"
#include "renderer/volume.h"

#include <glm/vec3.hpp>

#include <cstdint>

namespace leapscope::detail {

// Sample indices stay below this (a ray of 2^30 samples is far beyond any volume and step).
constexpr int32_t kMaxSampleIndex = 1 << 30;

// Rays are set up kRayW at a time in double precision, one vector register wide: 8 with
// AVX-512, 4 with AVX, else 2 (SSE2). (Eight lanes as two AVX registers were no faster; see
// docs/performance.md.)
#if defined(__AVX512F__)
constexpr int kRayW = 8;
#elif defined(__AVX__)
constexpr int kRayW = 4;
#else
constexpr int kRayW = 2;
#endif

// One ray in index space.
struct Ray {
    glm::vec3 o, d;                // index-space origin and direction (per mm of t)
    glm::vec3 dirWorld;            // unit direction in grid axes, mm (for the headlight)
    int32_t jBegin = 0, jEnd = 0;  // lattice samples [jBegin, jEnd) inside the volume
    glm::vec3 position(int32_t j, float dt) const {
        const float t = static_cast<float>(j) * dt;
        return o + t * d;
    }
};

// Ray parameter interval inside the box [lo, hi] (index space), clipped to t >= 0, for the ray
// o + t d given as o and invD = 1 / d (per axis, computed once per ray by the caller).
bool clipToBox(const glm::dvec3& o, const glm::dvec3& invD, const glm::dvec3& lo,
               const glm::dvec3& hi, double& t0, double& t1);

// The lattice indices [j0, j1) with t_j in [t0, t1] ([0, 0) when the ray missed).
void latticeRange(bool hit, double t0, double t1, double dt, int32_t& j0, int32_t& j1);

// Throws std::invalid_argument naming the first setting out of range for a width x height frame.
void checkRenderSettings(const RenderSettings& s, int width, int height);

// Everything about a frame's rays that is fixed for the frame.
struct Frame {
    // The camera for a width x height image of `volume`, sampled as `settings` say (the settings
    // are checked by render() before).
    Frame(const Camera& camera, int width, int height, const Volume& volume,
          const RenderSettings& settings);

    CameraFrame cam;  // in the volume's grid axes (cameraInGridAxes): world = grid for the rays
    glm::dvec3 origin, spacing, invSpacing;  // the volume's, in mm
    glm::dvec3 boxLo, boxHi;                 // the volume's extent in index space
    double dtD;                              // the step, mm
    float dt;                                // the same in float: Ray::position()'s step
    float ert;                               // early-termination opacity
    Shading shade;
    glm::vec3 gradScale;  // per-axis 1/spacing, normalised to a largest component of 1

    // The ray through image position (px, py), with its samples inside the box [lo, hi].
    Ray rayThrough(double px, double py, const glm::dvec3& lo, const glm::dvec3& hi) const;
    // Pixel (x, y)'s ray with its samples inside the volume.
    Ray makeRay(int x, int y) const { return rayThrough(x + 0.5, y + 0.5, boxLo, boxHi); }
    // makeRay() for kRayW pixels at once.
    void makeRays(const int x[kRayW], const int y[kRayW], Ray out[kRayW]) const;

    // A detector pixel's ray, and its test range [j0, j1): the ray inside the box grown by the
    // detectors' dilation, [growLo, growHi], at least the ray's own samples. A ray that misses
    // the grown box gets [kMaxSampleIndex, kMaxSampleIndex): all its samples are outside, so the
    // search proves them all (up to its depth limit).
    Ray detectorRay(int x, int y, const glm::dvec3& growLo, const glm::dvec3& growHi, int32_t& j0,
                    int32_t& j1) const;
    // detectorRay() for kRayW pixels at once, without the rays' own sample ranges (jBegin,
    // jEnd), which the search does not read: the grown box contains the volume's box and
    // clipping is monotonic in the box, so the grown range already holds the ray's own samples.
    void detectorRays(const int x[kRayW], const int y[kRayW], const glm::dvec3& growLo,
                      const glm::dvec3& growHi, Ray out[kRayW], int32_t j0[kRayW],
                      int32_t j1[kRayW]) const;

  private:
    void setUp(double px, double py, Ray& r, glm::dvec3& ov, glm::dvec3& dv) const;
};

}  // namespace leapscope::detail
