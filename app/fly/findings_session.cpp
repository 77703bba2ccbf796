#include "app/fly/findings_session.h"

#include "app/key_image.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace leapscope {

namespace fs = std::filesystem;

FindingsSession::FindingsSession(fs::path file, std::string volume,
                                 std::vector<glm::dvec3> centerline)
    : file_(std::move(file)), centerline_(std::move(centerline)) {
    findings_.volume = std::move(volume);
}

size_t FindingsSession::load() {
    std::error_code ec;
    if (!fs::exists(file_, ec)) return 0;
    const std::string volume = findings_.volume;
    findings_ = readFindings(file_);
    if (findings_.volume.empty()) findings_.volume = volume;
    unsaved_ = false;
    return findings_.findings.size();
}

const Finding* FindingsSession::finding(int number) const { return findings_.find(number); }

Finding* FindingsSession::mutableFinding(int number) { return findings_.find(number); }

void FindingsSession::startMarking() {
    step_ = Step::Mark;
    active_ = 0;
    pendingEnd_.reset();
}

bool FindingsSession::startMeasuring(int number) {
    if (!finding(number)) return false;
    step_ = Step::FirstEnd;
    active_ = selected_ = number;
    pendingEnd_.reset();
    return true;
}

void FindingsSession::cancel() {
    step_ = Step::Idle;
    active_ = 0;
    pendingEnd_.reset();
}

std::string FindingsSession::prompt() const {
    const std::string n = std::to_string(active_);
    switch (step_) {
        case Step::Mark:
            return "click the finding on the wall (in the 3-D view or a slice); Esc cancels";
        case Step::FirstEnd:
            return "finding " + n +
                   ": click one end of its largest diameter; Esc leaves it unmeasured";
        case Step::SecondEnd:
            return "finding " + n + ": click the other end of its largest diameter";
        case Step::Idle:
            break;
    }
    return {};
}

int FindingsSession::click(const glm::dvec3& p, const Camera& camera) {
    switch (step_) {
        case Step::Mark: {
            Finding f;
            f.number = findings_.nextNumber();
            f.positionMm = p;
            f.centerlineMm = distanceFromRectumMm(centerline_, p);
            if (camera.projection == Projection::Perspective) {
                try {
                    f.view = poseFromCamera(0.0, camera);
                } catch (const std::invalid_argument&) {
                    // A degenerate camera has no view to go back to; the finding stands.
                }
            }
            findings_.findings.push_back(f);
            active_ = selected_ = f.number;
            step_ = Step::FirstEnd;
            changed();
            return f.number;
        }
        case Step::FirstEnd:
            pendingEnd_ = p;
            step_ = Step::SecondEnd;
            return 0;
        case Step::SecondEnd: {
            const int number = active_;
            if (Finding* f = mutableFinding(number)) {
                f->measureMm = std::make_pair(*pendingEnd_, p);
                changed();
            }
            cancel();
            return number;
        }
        case Step::Idle:
            break;
    }
    return 0;
}

bool FindingsSession::setNote(int number, const std::string& note) {
    Finding* f = mutableFinding(number);
    if (!f || f->note == note) return false;
    f->note = note;
    changed();
    return true;
}

bool FindingsSession::setKeyImage(int number, const std::string& fileName) {
    Finding* f = mutableFinding(number);
    if (!f) return false;
    f->keyImage = fileName;
    changed();
    return true;
}

bool FindingsSession::remove(int number) {
    std::vector<Finding>& all = findings_.findings;
    const auto it =
        std::find_if(all.begin(), all.end(), [&](const Finding& f) { return f.number == number; });
    if (it == all.end()) return false;
    // Only a key image of leapscope's own name goes, and only once the file no longer names it:
    // a hand-edited key_image may name any file of the folder.
    if (it->keyImage == keyImageName(file_, number)) staleImages_.push_back(it->keyImage);
    all.erase(it);
    if (selected_ == number) selected_ = 0;
    if (active_ == number) cancel();
    changed();
    return true;
}

void FindingsSession::save() {
    writeFindings(findings_, file_);
    unsaved_ = false;
    for (const std::string& name : staleImages_) {
        std::error_code ec;  // a key image already gone is no loss
        fs::remove(file_.parent_path() / name, ec);
    }
    staleImages_.clear();
}

fs::path FindingsSession::keyImagePath(int number) const {
    return file_.parent_path() / keyImageName(file_, number);
}

std::string keepFinding(FindingsSession& s, int number, const Image& view3d, const Camera& camera,
                        const Volume& volume, bool& ok) {
    ok = false;
    const Finding* f = s.finding(number);
    if (!f) return "no finding " + std::to_string(number);
    std::string said = "finding " + std::to_string(number);
    if (f->sizeMm()) said += ": " + sizeText(*f);
    try {
        if (view3d.width > 0) {
            const fs::path image = s.keyImagePath(number);
            writeImage(keyImage(view3d, camera, *f, volume), image);
            s.setKeyImage(number, image.filename().string());
        }
        s.save();
    } catch (const std::exception& e) {
        return said + ", not saved: " + e.what();
    }
    ok = true;
    return said + ", saved in " + s.file().filename().string();
}

std::string saveIfUnsaved(FindingsSession& s) {
    if (!s.unsaved()) return {};
    try {
        s.save();
    } catch (const std::exception& e) {
        return e.what();
    }
    return {};
}

std::optional<Camera> viewOfFinding(const Finding& f, const std::vector<glm::dvec3>& centerline,
                                    double fovDeg) {
    if (f.view) return cameraFromPose(*f.view);
    if (centerline.empty()) return std::nullopt;
    const auto nearest = std::min_element(
        centerline.begin(), centerline.end(), [&](const glm::dvec3& a, const glm::dvec3& b) {
            return glm::length(a - f.positionMm) < glm::length(b - f.positionMm);
        });
    if (glm::length(f.positionMm - *nearest) < 1e-6) return std::nullopt;
    Camera c;
    c.eye = *nearest;
    c.lookAt = f.positionMm;
    c.fovYDeg = fovDeg;
    const glm::dvec3 view = glm::normalize(c.lookAt - c.eye);
    // +z (the head) unless the view is along it, then +y (posterior).
    c.up = std::abs(view.z) < 0.99 ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(0.0, 1.0, 0.0);
    return c;
}

}  // namespace leapscope
