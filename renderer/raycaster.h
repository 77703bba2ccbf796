// Ray casting with optional space leaping.
//
//   RenderStats render(volume, tf, camera, settings, image[, depth])
//
// Front-to-back compositing of post-classified, step-corrected samples on the lattice
// t_j = j * dt (camera.h), with early ray termination and optional gradient shading by a
// headlight. The leap modes change where rays start, never what they composite:
//   None    every ray samples from where it enters the volume.
//   Buffer  Lakare & Kaufman: detector rays find how far the empty space reaches, the leap
//           buffer spreads it to neighbouring rays, which start there (leap_buffer.h).
//   Oracle  every ray starts at its first sample whose cell is not empty, found by brute force
//           before the timed part: the ideal any image-space first-hit leaping can reach.
// Buffer and Oracle images are bit-identical to None wherever leaping runs (see raycaster.cpp,
// "Why leaping is exact"). Where the conditions of the guarantee fail the renderer limits or
// drops leaping and says so in RenderStats::leapNote. Asked for, a frame also gives each pixel's
// first-hit depth (DepthImage), the same in every leap mode.
#pragma once

#include "renderer/camera.h"
#include "renderer/image.h"
#include "renderer/transfer_function.h"
#include "renderer/volume.h"

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace leapscope {

class GradientVolume;  // gradient_volume.h

enum class LeapMode { None, Buffer, Oracle };

const char* leapModeName(LeapMode mode);
// Parses "none", "buffer" or "oracle"; throws std::invalid_argument naming the valid choices.
LeapMode parseLeapMode(const std::string& name);

// How shading estimates the gradient (the surface normal) at a visible sample. Either way the
// opacity of every sample is the trilinear sample's, so leaping is exact for both.
//   Central  central differences of the trilinear field, one voxel either side (6 trilinear
//            samples from 32 voxels). Identical to trilinear interpolation of the grid's central
//            differences; it kinks at every voxel plane, which shows on walls as a ripple.
//   BSpline  the gradient of the cubic B-spline through the voxels (4 x 4 x 4 voxels): smooth,
//            and smoothing (docs: README, "Reconstruction").
//   Precomputed  the B-spline gradient at every voxel, built once (GradientVolume, 12 bytes per
//            voxel, RenderSettings::gradientVolume), interpolated trilinearly (8 voxels): the
//            B-spline's smoothing across the axes, central differences' kinks at voxel planes.
enum class GradientFilter { Central, BSpline, Precomputed };

const char* gradientFilterName(GradientFilter filter);
// Parses "central", "bspline" or "precomputed"; throws std::invalid_argument naming the choices.
GradientFilter parseGradientFilter(const std::string& name);

// How a sample's value is reconstructed from the voxels (the value classified, so the wall's
// place and shape).
//   Trilinear  the 8 voxels of the sample's cell: continuous, with a kink at every voxel plane.
//   BSpline    the uniform cubic B-spline through the voxels (4 x 4 x 4 voxels, not prefiltered,
//              so it smooths as a scanner's point-spread function does): C2, and its gradient
//              is the BSpline gradient filter's. Its weights are not negative, so a sample lies
//              within its 64 voxels' range; the empty-space tests cover that whole support, and
//              leaping stays exact (raycaster.cpp, point (1)).
enum class SampleFilter { Trilinear, BSpline };

const char* sampleFilterName(SampleFilter filter);
// Parses "trilinear" or "bspline"; throws std::invalid_argument naming the choices.
SampleFilter parseSampleFilter(const std::string& name);

struct Shading {
    float ambient = 0.25f;
    float diffuse = 0.75f;
    float specular = 0.35f;
    int shininess = 24;  // specular exponent
};

struct RenderSettings {
    double stepMm = 0.5;           // sample spacing along every ray (mm), > 0
    double referenceStepMm = 1.0;  // the step the transfer function's opacities are given for
    LeapMode leap = LeapMode::Buffer;
    bool shading = true;  // gradient shading; off costs nothing per sample
    // The B-spline: no voxel-grid ripple on the plain wall, a third of central differences'
    // normal error there, for 1.19x the time of a leaped frame (README, "Reconstruction").
    GradientFilter gradient = GradientFilter::BSpline;
    // Trilinear: the B-spline doubles a leaped frame for a 2% smaller normal error against the
    // truth (README, "Reconstruction").
    SampleFilter sampling = SampleFilter::Trilinear;
    // The Precomputed filter's gradient volume, built from the volume rendered (render() throws
    // std::invalid_argument without one that fits it); unused by the other filters.
    std::shared_ptr<const GradientVolume> gradientVolume;
    Shading shade;
    float earlyTermination = 0.99f;  // stop a ray once its opacity reaches this (1: never)
    // Largest dilation (in voxels of the finest axis) of a detector's empty-space test. With
    // perspective the dilation grows with depth, so this bounds how deep leaping reaches: the
    // perspective accuracy bound of the paper's section 4.1 (see raycaster.cpp).
    double maxDilationVoxels = 1.0;
    int tileSize = 16;  // pixels per side of a parallel work item of the cast (rows, of the
                        // fill; the search works in cells of 32 x 32 pixels)
};

// Everything a frame did. Counts are exact and do not depend on the thread count.
struct RenderStats {
    LeapMode leap = LeapMode::None;         // the mode that actually ran
    int64_t rays = 0;                       // pixels
    int64_t detectorRays = 0;               // Buffer: rays cast from detector pixels
    int64_t leapRays = 0;                   // Buffer: rays cast from leap-buffer pixels
    int64_t blockRays = 0;                  // Buffer: coarse detectors, one per 8x8, 16x16 and
                                            // 32x32 pixels (the levels that are on)
    int64_t raysInVolume = 0;               // rays that have at least one sample in the volume
    int64_t samplesInterpolated = 0;        // samples classified (not counting gradients)
    int64_t shadedSamples = 0;              // samples shaded (one gradient estimate each)
    int64_t emptyCellTests = 0;             // empty-cell / empty-box tests
    int64_t samplesLeaped = 0;              // samples leap (or oracle) rays started past
    int64_t samplesSkippedByDetectors = 0;  // samples detector rays proved empty by tests
    int64_t raysLimited = 0;                // leap rays whose leap was cut by the depth bound or
                                            // by the 16-bit saturation
    double detectMs = 0.0;                  // Buffer: block and detector rays' empty-space search
    double fillMs = 0.0;                    // Buffer: filling the leap buffer
    double castMs = 0.0;                    // compositing every ray (detector rays included)
    double totalMs = 0.0;                   // the timed frame
    double oraclePrepassMs = 0.0;           // Oracle: the untimed brute-force search
    double leapDepthLimitMm = 0.0;          // Buffer: deepest leap allowed (inf when unlimited)
    int64_t leapBytes = 0;  // Buffer: the leap buffer's and its search's per-frame arrays, which
                            // the rendering thread keeps from frame to frame
    std::string leapNote;   // why leaping was limited or dropped, empty when it was not

    double samplesPerRay() const { return rays ? double(samplesInterpolated) / rays : 0.0; }
};

// Per pixel, the ray parameter t (mm along the pixel's ray, as camera.h parameterises it) of the
// first sample whose classified opacity is not 0; +infinity where the ray has none.
// CameraFrame::pointOnRay() gives its position in the world.
struct DepthImage {
    int width = 0, height = 0;
    std::vector<float> t;  // row-major, y down

    void resize(int w, int h) {  // every pixel +infinity
        width = w;
        height = h;
        t.assign(static_cast<size_t>(w) * h, std::numeric_limits<float>::infinity());
    }
    float at(int x, int y) const { return t[size_t(y) * width + x]; }
};

// Renders into `image` (resized to width x height) and, when `depth` is not null, the first-hit
// depth into it (resized too); without it a frame does no depth work at all. Throws
// std::invalid_argument for bad settings or a degenerate camera; never inside the per-sample
// loops.
RenderStats render(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                   int width, int height, const RenderSettings& settings, Image& image,
                   DepthImage* depth = nullptr);

// Moves every finite first-hit depth in `depth` (render()'s for the same volume, transfer
// function, camera, size and settings, in any leap mode) from its lattice sample t_j to where
// the classified opacity rises above 0 between t_(j-1) (invisible) and t_j (visible), found by
// 20 bisections on the renderer's own rays, reconstruction (settings.sampling) and table, down
// to float's resolution of t (a crossing: where visibility changes more than once between two
// samples, one of them). The lattice's error of up to a step goes, the reconstruction's stays.
// A hit on a ray's first sample in the volume stays. The same depth in every leap mode gives
// the same refinement.
// Throws std::invalid_argument as render() does, or when `depth` is not width x height.
void refineFirstHits(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                     int width, int height, const RenderSettings& settings, DepthImage& depth);
// refineFirstHits() for pixel (x, y) alone, whose depth is t (a click on the view).
float refineFirstHit(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                     int width, int height, const RenderSettings& settings, int x, int y, float t);

// The gradient shading estimates at index-space position p of `volume` with `filter`, in value
// per mm along the grid axes (volume.h): the shading normal is its direction. The renderer's
// own arithmetic, in float; for measurements and tests. Precomputed needs `gradients`, built
// from `volume` (std::invalid_argument otherwise).
glm::dvec3 shadingGradient(const Volume& volume, GradientFilter filter, const glm::dvec3& p,
                           const GradientVolume* gradients = nullptr);

}  // namespace leapscope
