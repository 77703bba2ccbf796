// The slice views' mappings (app/fly/slice_views.h), without a window: the layout, the planes,
// window position -> slice pixel -> voxel, the 3-D view's surface point, paging, window/level
// dragging, the planes' lines over the 3-D view and the click timing.
#include "app/fly/slice_views.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace leapscope {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

const glm::dmat3 kAboutZ(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));

Camera lookingAlongZ(const glm::dvec3& eye) {
    Camera c;
    c.eye = eye;
    c.lookAt = eye + glm::dvec3(0, 0, 1);
    c.up = {0, -1, 0};
    c.fovYDeg = 60.0;
    return c;
}

TEST(SliceViews, LayoutFitsA1280x800WindowAndHidesCleanly) {
    const FlyLayout l = flyLayout(1280, 800, true);
    EXPECT_EQ(l.view3d.width, 768);
    EXPECT_EQ(l.view3d.height, 800);
    const int x[] = {768, 1024, 768, 1024}, y[] = {0, 0, 256, 256};
    for (int i = 0; i < kSliceViews; ++i) {
        EXPECT_EQ(l.slices[i].x, x[i]);
        EXPECT_EQ(l.slices[i].y, y[i]);
        EXPECT_EQ(l.slices[i].width, 256);
        EXPECT_EQ(l.slices[i].height, 256);
    }
    const FlyLayout off = flyLayout(1280, 800, false);
    EXPECT_EQ(off.view3d.width, 1280);
    for (const ViewRect& r : off.slices) EXPECT_TRUE(r.empty());
    EXPECT_TRUE(flyLayout(60, 30, true).slices[0].empty()) << "too small to read";
    // Any size: the views lie in the window, side by side, never overlapping.
    for (int w : {320, 641, 1024, 1920, 3000}) {
        for (int h : {200, 480, 799, 1200}) {
            for (double share : {0.0, 0.4, 1.0}) {
                const FlyLayout a = flyLayout(w, h, true, share);
                EXPECT_GE(a.view3d.width, w * 0.4 - 1) << w << "x" << h;
                for (const ViewRect& r : a.slices) {
                    if (r.empty()) continue;
                    EXPECT_GE(r.x, a.view3d.width);
                    EXPECT_LE(r.x + r.width, w);
                    EXPECT_LE(r.y + r.height, h);
                }
            }
        }
    }
}

TEST(SliceViews, PlanesPassThroughTheFocusAndZoomAboutIt) {
    const Volume v(VoxelType::I16, {40, 30, 20}, {0.8, 0.8, 2.5}, {-10.0, 5.0, 100.0});
    const glm::dvec3 focus(3.0, 15.0, 120.0);
    const Camera cam = lookingAlongZ(focus);
    for (SliceOrientation o : kSliceViewOrder) {
        SCOPED_TRACE(sliceOrientationName(o));
        const SlicePlane p = slicePlaneFor(o, v, focus, cam, 200, 160);
        EXPECT_NEAR(glm::dot(focus - p.center, p.normal()), 0.0, 1e-9);
        // At zoom 1 the whole volume is in view: its box's corners project inside.
        const glm::dvec3 lo = v.boundsMinMm(), hi = v.boundsMaxMm();
        for (int c = 0; c < 8; ++c) {
            const glm::dvec3 corner(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z);
            const glm::dvec2 xy = sliceImagePosition(p, 200, 160, corner);
            EXPECT_GE(xy.x, -1e-9);
            EXPECT_LE(xy.x, 200 + 1e-9);
            EXPECT_GE(xy.y, -1e-9);
            EXPECT_LE(xy.y, 160 + 1e-9);
        }
        // Zooming keeps the focus where it is on screen.
        const glm::dvec2 at1 = sliceImagePosition(p, 200, 160, focus);
        const SlicePlane z = slicePlaneFor(o, v, focus, cam, 200, 160, 5.0);
        EXPECT_NEAR(z.pixelMm.x, p.pixelMm.x / 5.0, 1e-12);
        const glm::dvec2 at5 = sliceImagePosition(z, 200, 160, focus);
        EXPECT_NEAR(at5.x, at1.x, 1e-6);
        EXPECT_NEAR(at5.y, at1.y, 1e-6);
    }
    // The oblique plane faces the camera.
    const SlicePlane ob = slicePlaneFor(SliceOrientation::Oblique, v, focus, cam, 100, 100);
    EXPECT_NEAR(glm::length(ob.normal() - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
}

// A click on a marker voxel, wherever it is drawn, maps back to that voxel, also in a rotated
// volume.
TEST(SliceViews, ClicksMapToTheVoxelUnderTheCursor) {
    for (const glm::dmat3& d : {glm::dmat3(1.0), kAboutZ}) {
        Volume v(VoxelType::I16, {24, 20, 16}, {1.0, 1.25, 2.0}, {5.0, -8.0, 30.0}, d);
        const glm::i64vec3 marker(17, 3, 11);
        v.setValue(marker.x, marker.y, marker.z, 1000.0);
        const glm::dvec3 m = v.placement().indexToWorld(glm::dvec3(marker));
        const Camera cam = lookingAlongZ(m + glm::dvec3(1.0, -2.0, -5.0));
        const ViewRect view{700, 30, 256, 256};
        for (SliceOrientation o : kSliceViewOrder) {
            for (double zoom : {1.0, 6.0}) {
                SCOPED_TRACE(std::string(sliceOrientationName(o)) + " zoom " +
                             std::to_string(zoom));
                const SlicePlane p = slicePlaneFor(o, v, m, cam, view.width, view.height, zoom);
                const glm::dvec2 mouse =
                    imageToView(view, view.width, view.height,
                                sliceImagePosition(p, view.width, view.height, m));
                const std::optional<glm::ivec2> px =
                    pixelUnder(view, view.width, view.height, mouse);
                ASSERT_TRUE(px.has_value());
                const glm::dvec3 world =
                    slicePointMm(p, view.width, view.height, glm::dvec2(*px) + 0.5);
                // The pixel's centre is within half a pixel's diagonal of the marker.
                EXPECT_LE(glm::length(world - m), 0.5 * std::sqrt(2.0) * p.pixelMm.x + 1e-9);
                ASSERT_LE(p.pixelMm.x, 0.25) << "the volume fills the view";
                EXPECT_EQ(glm::round(v.placement().worldToIndex(world)), glm::dvec3(marker));
                // What the view shows there is the marker, trilinear from within a fifth of
                // a voxel (spacings >= 1 mm): at least 1000 * 0.8^3.
                const std::vector<float> s = reslice(v, p, view.width, view.height);
                EXPECT_GE(s[size_t(px->y) * view.width + px->x], 512.0f);
            }
        }
    }
    EXPECT_FALSE(pixelUnder({10, 10, 20, 20}, 20, 20, {9.9, 15.0}).has_value());
    EXPECT_FALSE(pixelUnder({10, 10, 20, 20}, 20, 20, {15.0, 30.0}).has_value());
    // A half-size image (adaptive resolution) drawn over the whole view.
    EXPECT_EQ(*pixelUnder({100, 0, 200, 100}, 100, 50, {299.9, 99.9}), glm::ivec2(99, 49));
    const glm::dvec2 back = viewToImage({100, 0, 200, 100}, 100, 50,
                                        imageToView({100, 0, 200, 100}, 100, 50, {12.5, 7.25}));
    EXPECT_EQ(back, glm::dvec2(12.5, 7.25));
}

TEST(SliceViews, TheSurfacePointLiesOnThePixelsRayAtItsDepth) {
    const Camera cam = lookingAlongZ({1.0, 2.0, 3.0});
    DepthImage depth;
    depth.resize(8, 6);
    depth.t[size_t(2 * 8 + 5)] = 12.5f;
    const std::optional<glm::dvec3> p = surfacePointAt(cam, depth, {5, 2});
    ASSERT_TRUE(p.has_value());
    glm::dvec3 o, dir;
    CameraFrame(cam, 8, 6).ray(5, 2, o, dir);
    EXPECT_NEAR(glm::length(*p - (o + 12.5 * dir)), 0.0, 1e-12);
    EXPECT_FALSE(surfacePointAt(cam, depth, {4, 2}).has_value()) << "nothing hit: +inf";
    EXPECT_FALSE(surfacePointAt(cam, depth, {8, 2}).has_value());
    EXPECT_FALSE(surfacePointAt(cam, depth, {-1, 0}).has_value());
}

TEST(SliceViews, ARefinedSurfacePointLiesOnTheReconstructedWall) {
    // A ramp along z (value = z voxels x 10) seen along +z, opaque from value 55 on: the wall is
    // the plane z = 5.5. The frame's depth is its first sample past the plane, up to a step
    // behind; refined, the point lies on the plane (trilinear is exact on a ramp).
    Volume v(VoxelType::F32, {12, 12, 12});
    for (int k = 0; k < 12; ++k)
        for (int j = 0; j < 12; ++j)
            for (int i = 0; i < 12; ++i) v.setValue(i, j, k, 10.0 * k);
    const TransferFunction tf({{55.0, {1, 1, 1, 0}}, {55.0, {1, 1, 1, 1}}});
    const Camera cam = lookingAlongZ({5.3, 5.6, -4.0});
    RenderSettings s;
    s.stepMm = 0.7;
    Image img;
    DepthImage depth;
    render(v, tf, cam, 8, 6, s, img, &depth);
    const std::optional<glm::dvec3> coarse = surfacePointAt(cam, depth, {3, 2});
    const std::optional<glm::dvec3> fine =
        refinedSurfacePointAt(v, tf, s, cam, depth, glm::ivec2(3, 2));
    ASSERT_TRUE(coarse && fine);
    EXPECT_GT(coarse->z - 5.5, 0.05) << "the lattice sample lies past the wall here";
    EXPECT_NEAR(fine->z, 5.5, 1e-3);
    EXPECT_LT(glm::length(*fine - *coarse), s.stepMm);
    depth.t.assign(depth.t.size(), std::numeric_limits<float>::infinity());
    EXPECT_FALSE(refinedSurfacePointAt(v, tf, s, cam, depth, glm::ivec2(3, 2)).has_value());
}

TEST(SliceViews, PagesByOneVoxelAlongTheNormal) {
    const Volume v(VoxelType::U8, {4, 4, 4}, {0.7, 0.9, 2.5});
    EXPECT_DOUBLE_EQ(pageStepMm(v, {0, 0, 1}), 2.5);
    EXPECT_DOUBLE_EQ(pageStepMm(v, {0, -3, 0}), 0.9);
    EXPECT_DOUBLE_EQ(pageStepMm(v, {1, 0, 0}), 0.7);
    // Rotated a quarter turn about z: the world's x is the grid's -y.
    const Volume r(VoxelType::U8, {4, 4, 4}, {0.7, 0.9, 2.5}, glm::dvec3(0.0), kAboutZ);
    EXPECT_NEAR(pageStepMm(r, {1, 0, 0}), 0.9, 1e-12);
    EXPECT_LT(pageStepMm(v, glm::dvec3(1, 1, 1)), 0.7) << "oblique: below the finest spacing";
}

TEST(SliceViews, DraggingWidensTheWindowAndRaisesTheLevel) {
    const WindowLevel w = dragWindow({400.0, 40.0}, 10.0, -5.0);
    EXPECT_EQ(w.width, 440.0);
    EXPECT_EQ(w.level, 30.0);
    EXPECT_EQ(dragWindow({400.0, 40.0}, -1000.0, 0.0).width, 1.0) << "never below 1 HU";
}

// A camera facing the plane z = 50: the lines of the plane x = 3 lie on the pixels whose
// surface point is within a pixel's footprint of x = 3, one per row, and nowhere the ray missed.
TEST(SliceViews, PlaneLinesFollowWhereThePlaneCutsTheSurface) {
    const Camera cam = lookingAlongZ({0.0, 0.0, 0.0});
    const int w = 64, h = 48;
    const CameraFrame frame(cam, w, h);
    DepthImage depth;
    depth.resize(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            glm::dvec3 o, d;
            frame.ray(x, y, o, d);
            if (y < 8) continue;  // the top rows hit nothing
            depth.t[size_t(y * w + x)] = float((50.0 - o.z) / d.z);
        }
    }
    const std::vector<uint8_t> rgba =
        planeLinesOverlay(cam, depth, {{{3.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {10, 20, 30}}});
    ASSERT_EQ(rgba.size(), size_t(w * h * 4));
    const double footprint =
        50.0 / frame.focalPixels() * 1.2;  // mm per pixel at z = 50, with slack
    for (int y = 0; y < h; ++y) {
        int inRow = 0;
        for (int x = 0; x < w; ++x) {
            const uint8_t* p = &rgba[size_t(y * w + x) * 4];
            if (p[3] == 0) continue;
            ++inRow;
            EXPECT_EQ(p[0], 10);
            const glm::dvec3 s = frame.pointOnRay(x, y, depth.at(x, y));
            EXPECT_NEAR(s.x, 3.0, footprint) << x << ", " << y;
        }
        EXPECT_EQ(inRow, y < 8 ? 0 : 1) << "row " << y;
    }
}

// A fold in front of the wall: its pixels (z = 20) and the wall's (z = 50) lie on opposite sides
// of the plane z = 35, but no surface crosses it, so there is no line along the fold's edge.
TEST(SliceViews, NoPlaneLineAlongAFoldsSilhouette) {
    const Camera cam = lookingAlongZ({0.0, 0.0, 0.0});
    const int w = 40, h = 30;
    const CameraFrame frame(cam, w, h);
    DepthImage depth;
    depth.resize(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            glm::dvec3 o, d;
            frame.ray(x, y, o, d);
            depth.t[size_t(y * w + x)] = float(((x < w / 2 ? 20.0 : 50.0) - o.z) / d.z);
        }
    }
    const std::vector<uint8_t> none =
        planeLinesOverlay(cam, depth, {{{0.0, 0.0, 35.0}, {0.0, 0.0, 1.0}, {1, 2, 3}}});
    for (size_t i = 3; i < none.size(); i += 4) ASSERT_EQ(none[i], 0) << "pixel " << i / 4;
    // The plane x = 1 cuts the wall (the fold lies at x < 0): a line, one pixel per row.
    const std::vector<uint8_t> cut =
        planeLinesOverlay(cam, depth, {{{1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {1, 2, 3}}});
    int lines = 0;
    for (size_t i = 3; i < cut.size(); i += 4) lines += cut[i] != 0;
    EXPECT_EQ(lines, h);
}

TEST(SliceViews, ASingleClickWaitsForTheDoubleClickTime) {
    SliceClicks c;
    c.press({1, {1.0, 2.0, 3.0}}, 10.0, false);
    EXPECT_FALSE(c.takeSingle(10.1, 0.3).has_value());
    const std::optional<SliceClicks::Click> one = c.takeSingle(10.31, 0.3);
    ASSERT_TRUE(one.has_value());
    EXPECT_EQ(one->view, 1);
    EXPECT_FALSE(c.takeSingle(11.0, 0.3).has_value()) << "once";
    // A double click: its first press never moves the camera.
    c.press({2, {4.0, 5.0, 6.0}}, 20.0, false);
    c.press({2, {4.0, 5.0, 6.0}}, 20.2, true);
    EXPECT_FALSE(c.takeSingle(30.0, 0.3).has_value());
    const std::optional<SliceClicks::Click> two = c.takeDouble();
    ASSERT_TRUE(two.has_value());
    EXPECT_EQ(two->pointMm, glm::dvec3(4.0, 5.0, 6.0));
    EXPECT_FALSE(c.takeDouble().has_value());
}

TEST(SliceViews, EdgesAreLabelledWithThePatientSides) {
    const auto sides = [](SliceOrientation o) {
        const SlicePlane p = standardPlane(o, glm::dvec3(0.0), 1.0);
        return std::string(patientSide(-p.right)) + patientSide(p.right) + patientSide(-p.down) +
               patientSide(p.down);  // left, right, top, bottom
    };
    EXPECT_EQ(sides(SliceOrientation::Axial), "RLAP");
    EXPECT_EQ(sides(SliceOrientation::Coronal), "RLSI");
    EXPECT_EQ(sides(SliceOrientation::Sagittal), "APSI");
}

}  // namespace
}  // namespace leapscope
