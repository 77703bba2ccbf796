// The peer benchmark: leapscope against VTK's CPU ray caster, vtkFixedPointVolumeRayCastMapper,
// on the same volume, views, transfer function, step, image size, shading and thread count,
// interleaved view by view so machine noise hits both alike (scripts/peer-bench.sh builds and
// runs it; README, "Speed").
//
// How the settings are matched:
// - Volume: the scene's voxels, shared with VTK without a copy (vtkImageData over the same
//   memory), at the same spacing and origin. VTK's image data here have no orientation, so VTK
//   sees a rotated grid axis-aligned, with each camera turned into the grid's axes
//   (cameraInGridAxes), which is how leapscope renders it too.
// - Views: the scene's views (for the built-in colon, its shipped path), as `leapscope bench`.
//   VTK's camera gets the same eye, look-at, up and vertical field of view, and a clipping range
//   from 0.01 mm to past the volume, so its rays start at the eye as leapscope's do.
// - Transfer function: the same control points, linear in between and constant beyond, in a
//   vtkColorTransferFunction and a vtkPiecewiseFunction; opacity per `reference_step_mm` (VTK's
//   scalar opacity unit distance), so both correct it to the step the same way.
// - Step: VTK's SampleDistance is the scene's step_mm, one ray per pixel (ImageSampleDistance 1),
//   automatic adjustment off. Trilinear interpolation in both.
// - Shading: VTK's ambient, diffuse, specular and specular power are leapscope's; VTK's renderer
//   makes its default headlight (white, at the camera), two-sided.
// - Threads: the same count for both (VTK's SetNumberOfThreads, TBB's global limit for leapscope).
//
// What differs, and so what the images show apart: VTK computes each voxel's gradient once per
// volume (central differences on the voxel grid) and quantises its direction for table-driven
// shading; leapscope shades every sample with the scene's gradient filter (the B-spline by
// default). VTK's headlight is one direction for the whole image, leapscope's the direction of
// each ray. VTK composites in fixed point (15 bits), terminates rays by its own threshold, and
// leaps empty space its own way: a min-max grid over blocks of voxels built with the gradients on
// the first frame, which the timed frames leave out (as they leave out leapscope's set-up).
//
// Times: VTK's are its mapper's own time to draw (vtkAbstractMapper::GetTimeToDraw; the window's
// Render() wall time is printed beside it), leapscope's the timed frame of `bench`. Each view is
// rendered `--repeat` times by each renderer and the median kept.
//
//   leapscope_vtk_peer_bench [--scene FILE] [--frames N] [--repeat N] [--size WxH] [--threads N]
//                            [--shading on|off] [--out side-by-side.png] [--check]
//
// --check (the CTest): exit 1 unless every leaped frame equals plain ray casting and the two
// renderers' images show the same geometry (see kCheck* below).
#include "app/bench.h"
#include "app/scene.h"
#include "app/statistics.h"
#include "navigation/default_path.h"
#include "renderer/image.h"
#include "renderer/raycaster.h"
#include "renderer/verify.h"

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <vtkAOSDataArrayTemplate.h>
#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkFixedPointVolumeRayCastMapper.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPiecewiseFunction.h>
#include <vtkPointData.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVersion.h>
#include <vtkVolume.h>
#include <vtkVolumeProperty.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

using namespace leapscope;

namespace {

// --check: the two renderers' images of the middle view must show the same folds in the same
// places. Their lighting models differ (see above), so the test is on where the luminance
// changes: the correlation of the two images' gradient magnitudes, and the pixels both show
// the wall in. Measured on the built-in colon at 256 x 256: 0.80 and 98%; a field of view 2
// degrees off gives 0.53, the eye 1 mm off 0.26. (Unshaded, every pixel of the lumen shows the
// same wall colour, which would test nothing.)
constexpr double kCheckEdgeCorrelation = 0.7;
constexpr double kCheckCoverageAgreement = 0.95;
// Unshaded (--shading off), the lighting no longer differs, and a translucent scene shows the
// opacity: on Neghip at 256 x 256 the mean luminance difference is 0.003, and 0.006 with VTK's
// opacity unit distance 25% off, 0.010 with its opacity points 5 values off, 0.022 with the
// field of view 2 degrees off.
constexpr double kCheckUnshadedMeanDifference = 0.0045;

// vtkImageData over the volume's own voxels (no copy; the volume outlives it).
template <typename T>
vtkSmartPointer<vtkImageData> wrapVolume(const Volume& v) {
    auto image = vtkSmartPointer<vtkImageData>::New();
    const glm::i64vec3 n = v.dims();
    image->SetDimensions(int(n.x), int(n.y), int(n.z));
    image->SetSpacing(v.spacing().x, v.spacing().y, v.spacing().z);
    image->SetOrigin(v.origin().x, v.origin().y, v.origin().z);
    auto scalars = vtkSmartPointer<vtkAOSDataArrayTemplate<T>>::New();
    scalars->SetNumberOfComponents(1);
    scalars->SetArray(const_cast<T*>(v.data<T>()), v.voxelCount(), /*save=*/1);
    image->GetPointData()->SetScalars(scalars);
    return image;
}

vtkSmartPointer<vtkImageData> wrapVolume(const Volume& v) {
    switch (v.type()) {
        case VoxelType::U8:
            return wrapVolume<uint8_t>(v);
        case VoxelType::U16:
            return wrapVolume<uint16_t>(v);
        case VoxelType::I16:
            return wrapVolume<int16_t>(v);
        case VoxelType::F32:
            return wrapVolume<float>(v);
    }
    return nullptr;
}

// The window's pixels (bottom row first, RGB) as an opaque leapscope image (top row first).
Image grab(vtkRenderWindow* window, int width, int height) {
    vtkNew<vtkWindowToImageFilter> grabber;
    grabber->SetInput(window);
    grabber->SetInputBufferTypeToRGB();
    grabber->ReadFrontBufferOff();
    grabber->Update();
    vtkImageData* out = grabber->GetOutput();
    auto* rgb = static_cast<unsigned char*>(out->GetScalarPointer());
    Image img;
    img.resize(width, height);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const unsigned char* p = rgb + 3 * (size_t(height - 1 - y) * width + x);
            img.at(x, y) = glm::vec4(p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f, 1.0f);
        }
    }
    return img;
}

float luminance(const glm::vec4& c) {  // over black: premultiplied colour is the colour shown
    return std::clamp(0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b, 0.0f, 1.0f);
}

struct Agreement {
    double meanDifference = 0.0;  // of luminance, 0..1
    double coverage = 0.0;        // share of pixels where both show something, or both nothing
    // Correlation (Pearson's) of the two images' luminance gradient magnitudes: where the folds'
    // edges and the wall's shading change, which a different lighting model leaves in place.
    double edgeCorrelation = 0.0;
};

std::vector<double> edges(const Image& img) {
    std::vector<double> g;
    for (int y = 1; y + 1 < img.height; ++y) {
        for (int x = 1; x + 1 < img.width; ++x) {
            const double dx = luminance(img.at(x + 1, y)) - luminance(img.at(x - 1, y));
            const double dy = luminance(img.at(x, y + 1)) - luminance(img.at(x, y - 1));
            g.push_back(std::hypot(dx, dy));
        }
    }
    return g;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
    const double ma = mean(a), mb = mean(b);
    double ab = 0.0, aa = 0.0, bb = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
        ab += (a[i] - ma) * (b[i] - mb);
        aa += (a[i] - ma) * (a[i] - ma);
        bb += (b[i] - mb) * (b[i] - mb);
    }
    return aa > 0.0 && bb > 0.0 ? ab / std::sqrt(aa * bb) : 0.0;
}

Agreement compare(const Image& a, const Image& b) {
    Agreement g;
    const size_t n = a.pixels.size();
    for (size_t i = 0; i < n; ++i) {
        const float la = luminance(a.pixels[i]), lb = luminance(b.pixels[i]);
        g.meanDifference += std::abs(la - lb);
        g.coverage += (la > 0.02f) == (lb > 0.02f);
    }
    g.meanDifference /= n;
    g.coverage /= n;
    g.edgeCorrelation = correlation(edges(a), edges(b));
    return g;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"leapscope against VTK's vtkFixedPointVolumeRayCastMapper, same scene and views"};
    std::string sceneFile, size = "512x512", out, shading;
    int frames = 8, repeat = 3, threads = int(tbb::info::default_concurrency());
    bool check = false;
    app.add_option("--scene", sceneFile, "Scene file (default: the built-in synthetic colon)")
        ->check(CLI::ExistingFile);
    app.add_option("--frames", frames, "Views along the path (default 8)")
        ->check(CLI::Range(1, 1000));
    app.add_option("--repeat", repeat, "Renders of each view per renderer; the median is kept")
        ->check(CLI::Range(1, 100));
    app.add_option("--size", size, "Image size WxH (default 512x512)");
    app.add_option("--threads", threads, "Threads for both renderers (default: all)")
        ->check(CLI::Range(1, 1024));
    app.add_option("--shading", shading, "Shading on or off, overriding the scene")
        ->check(CLI::IsMember({"on", "off"}));
    app.add_option("--out", out,
                   "Write the middle view, VTK | leapscope, side by side (.png, ...)");
    app.add_flag("--check", check,
                 "Exit 1 unless leaping is exact and the two renderers' images agree");
    CLI11_PARSE(app, argc, argv);
    int width = 0, height = 0;
    if (std::sscanf(size.c_str(), "%dx%d", &width, &height) != 2 || width < 8 || height < 8 ||
        width > 8192 || height > 8192) {
        std::cerr << "leapscope_vtk_peer_bench: --size: expected WxH, 8 to 8192 each, not '" << size
                  << "'\n";
        return 2;
    }
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

    Scene scene;
    std::vector<Camera> cameras;
    try {
        scene = sceneFile.empty() ? defaultColonScene() : loadScene(sceneFile);
        cameras = sceneFile.empty()
                      ? benchCameras(shippedColonPath(scene.truthCenterline()), frames)
                      : benchCameras(scene, frames);
    } catch (const std::exception& e) {
        std::cerr << "leapscope_vtk_peer_bench: " << e.what() << "\n";
        return 2;
    }
    scene.width = width;
    scene.height = height;
    if (!shading.empty()) scene.settings.shading = shading == "on";
    const Volume& volume = scene.volume;
    std::vector<Camera> vtkCameras;  // the same views in the grid's axes
    for (const Camera& c : cameras) {
        if (c.projection != Projection::Perspective) {
            std::cerr << "leapscope_vtk_peer_bench: only perspective views are compared\n";
            return 2;
        }
        vtkCameras.push_back(cameraInGridAxes(c, volume.placement()));
    }

    // VTK's side.
    vtkSmartPointer<vtkImageData> data = wrapVolume(volume);
    vtkNew<vtkColorTransferFunction> colour;
    vtkNew<vtkPiecewiseFunction> opacity;
    for (const TfPoint& p : scene.tf.points()) {
        colour->AddRGBPoint(p.value, p.rgba.r, p.rgba.g, p.rgba.b);
        opacity->AddPoint(p.value, p.rgba.a);
    }
    vtkNew<vtkVolumeProperty> property;
    property->SetColor(colour);
    property->SetScalarOpacity(opacity);
    property->SetScalarOpacityUnitDistance(scene.settings.referenceStepMm);
    property->SetInterpolationTypeToLinear();
    property->SetShade(scene.settings.shading ? 1 : 0);
    property->SetAmbient(scene.settings.shade.ambient);
    property->SetDiffuse(scene.settings.shade.diffuse);
    property->SetSpecular(scene.settings.shade.specular);
    property->SetSpecularPower(scene.settings.shade.shininess);
    vtkNew<vtkFixedPointVolumeRayCastMapper> mapper;
    mapper->SetInputData(data);
    mapper->SetSampleDistance(float(scene.settings.stepMm));
    mapper->SetImageSampleDistance(1.0f);
    mapper->AutoAdjustSampleDistancesOff();
    mapper->LockSampleDistanceToInputSpacingOff();
    mapper->SetNumberOfThreads(threads);
    vtkNew<vtkVolume> actor;
    actor->SetMapper(mapper);
    actor->SetProperty(property);
    vtkNew<vtkRenderer> renderer;
    renderer->AddVolume(actor);
    renderer->SetBackground(0.0, 0.0, 0.0);
    renderer->TwoSidedLightingOn();
    vtkNew<vtkRenderWindow> window;
    window->SetOffScreenRendering(1);
    window->SetMultiSamples(0);
    window->SetSize(width, height);
    window->AddRenderer(renderer);
    const double diagonalMm = glm::length(glm::dvec3(volume.dims()) * volume.spacing());
    auto vtkFrame = [&](const Camera& c) {
        vtkCamera* cam = renderer->GetActiveCamera();
        cam->SetPosition(c.eye.x, c.eye.y, c.eye.z);
        cam->SetFocalPoint(c.lookAt.x, c.lookAt.y, c.lookAt.z);
        cam->SetViewUp(c.up.x, c.up.y, c.up.z);
        cam->SetViewAngle(c.fovYDeg);
        cam->SetClippingRange(0.01, 2.0 * diagonalMm + glm::length(c.eye - volume.origin()));
        const auto t0 = std::chrono::steady_clock::now();
        window->Render();
        const double wall =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        return std::make_pair(mapper->GetTimeToDraw() * 1000.0, wall);
    };

    // leapscope's side: the three leap modes, each checked against plain ray casting.
    const LeapMode modes[] = {LeapMode::None, LeapMode::Buffer, LeapMode::Oracle};
    auto leapscopeFrame = [&](const Camera& c, LeapMode m, Image& img) {
        RenderSettings s = scene.settings;
        s.leap = m;
        return render(volume, scene.tf, c, width, height, s, img).totalMs;
    };
    // The middle view by both, VTK's image first.
    const size_t shown = cameras.size() / 2;
    auto both = [&] {
        vtkFrame(vtkCameras[shown]);
        std::pair<Image, Image> images{grab(window, width, height), {}};
        leapscopeFrame(cameras[shown], LeapMode::Buffer, images.second);
        return images;
    };

    std::fprintf(stderr, "peer bench: VTK's first frame (its gradients and min-max grid)...\n");
    const auto first = vtkFrame(vtkCameras[0]);
    std::vector<double> vtkMs, vtkWallMs, ms[3];
    int64_t differing = 0;
    Image plain, img;
    for (size_t f = 0; f < cameras.size(); ++f) {
        std::vector<double> v, vw, l[3];
        for (int r = 0; r < repeat; ++r) {
            const auto [draw, wall] = vtkFrame(vtkCameras[f]);
            v.push_back(draw);
            vw.push_back(wall);
            for (int m = 0; m < 3; ++m) {
                l[m].push_back(leapscopeFrame(cameras[f], modes[m], m == 0 ? plain : img));
                if (m > 0) differing += compareImages(img, plain).differingPixels;
            }
        }
        vtkMs.push_back(percentile(v, 0.5));
        vtkWallMs.push_back(percentile(vw, 0.5));
        for (int m = 0; m < 3; ++m) ms[m].push_back(percentile(l[m], 0.5));
        std::fprintf(stderr, "\rpeer bench: view %zu of %zu", f + 1, cameras.size());
    }
    std::fprintf(stderr, "\n");

    const auto [vtkImage, ours] = both();
    const Agreement agree = compare(vtkImage, ours);

    std::printf("%zu views of %s at %dx%d, %d %s, %s\n", cameras.size(),
                sceneFile.empty() ? "the built-in colon (its shipped path)" : sceneFile.c_str(),
                width, height, threads, threads == 1 ? "thread" : "threads",
                machineDescription().c_str());
    std::printf("step %.3g mm, opacity per %.3g mm, shading %s; VTK %s; median of %d renders\n\n",
                scene.settings.stepMm, scene.settings.referenceStepMm,
                scene.settings.shading ? "on" : "off", vtkVersion::GetVTKVersion(), repeat);
    std::printf("%-42s %9s %7s %14s\n", "renderer", "mean ms", "fps", "VTK's time / it");
    std::printf("%-42s %9.1f %7.2f %14s\n", "VTK vtkFixedPointVolumeRayCastMapper", mean(vtkMs),
                1000.0 / mean(vtkMs), "1.00x");
    for (int m = 0; m < 3; ++m) {
        const std::string name = std::string("leapscope, leap mode ") + leapModeName(modes[m]);
        std::printf("%-42s %9.1f %7.2f %13.2fx\n", name.c_str(), mean(ms[m]), 1000.0 / mean(ms[m]),
                    mean(vtkMs) / mean(ms[m]));
    }
    std::printf(
        "\nVTK: Render() of the window %.1f ms a frame (the mapper's draw and the image's "
        "way to the screen); its first frame %.0f ms\n",
        mean(vtkWallMs), first.second);
    std::printf(
        "images of view %zu: mean luminance difference %.4f%s, edges correlated %.2f, the same "
        "pixels lit in %.1f%%\n",
        shown + 1, agree.meanDifference, scene.settings.shading ? " (mostly the lighting)" : "",
        agree.edgeCorrelation, 100.0 * agree.coverage);
    std::printf("leapscope's leaped frames against plain ray casting: %lld pixels differ\n",
                static_cast<long long>(differing));
    if (!out.empty()) {
        Image side;
        side.resize(2 * width, height);
        for (int y = 0; y < height; ++y) {
            for (int x = 0; x < width; ++x) {
                side.at(x, y) = vtkImage.at(x, y);
                side.at(width + x, y) = ours.at(x, y);
            }
        }
        try {
            writeImage(side, out);
        } catch (const std::exception& e) {
            std::cerr << "leapscope_vtk_peer_bench: " << e.what() << "\n";
            return 2;
        }
        std::printf("wrote %s (VTK left, leapscope right)\n", out.c_str());
    }
    if (check) {
        const bool ok =
            differing == 0 && agree.edgeCorrelation >= kCheckEdgeCorrelation &&
            agree.coverage >= kCheckCoverageAgreement &&
            (scene.settings.shading || agree.meanDifference <= kCheckUnshadedMeanDifference);
        std::printf("%s\n", ok ? "check passed" : "FAIL: see the figures above");
        return ok ? 0 : 1;
    }
    return 0;
}
