// NIfTI-1 and NIfTI-2 reading and writing through libnifti2 (the rules are in nifti.h).
//
// libnifti2 reads and byte-swaps the header, computes the qform from its quaternion and builds
// the header for writing. It also "repairs" some fields silently (a NaN scl_slope or quaternion
// becomes 0, a non-positive pixdim becomes 1) and its data loader zeroes non-finite floats and
// allocates a buffer of its own, so leapscope checks the raw header fields itself and reads the
// voxels straight into the Volume.
#include "datasets/nifti.h"

#include "datasets/detail/io_common.h"
#include "datasets/detail/resample.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <nifti2_io.h>
#include <type_traits>
#include <utility>

namespace leapscope {

using namespace detail;

namespace {

// Axes whose cosine is at most this are orthogonal up to float rounding (NIfTI-1 stores the
// affine in float); checkedRotation() re-orthonormalises them.
constexpr double kRoundingCosine = 1e-6;
// Up to this, still orthogonal (a writer's limited precision; the shear moves a voxel 512 steps
// out by 0.05 voxels at most): re-orthonormalised with a note. Beyond, a real shear.
constexpr double kOrthogonalCosine = 1e-4;

constexpr const char* kSupportedTypes =
    "leapscope reads uint8, int8, uint16, int16, uint32, int32, uint64, int64, float32 and "
    "float64";

// libnifti prints its complaints to stderr (debug level 1 by default); leapscope reports
// failures itself, in its messages. Upper-case extensions (.NII.GZ) are names like any other.
void setUpLibnifti() {
    static std::once_flag once;
    std::call_once(once, [] {
        nifti_set_debug_level(0);
        nifti_set_allow_upper_fext(1);
    });
}

struct NiftiImageFree {
    void operator()(nifti_image* p) const { nifti_image_free(p); }
};
using NiftiImagePtr = std::unique_ptr<nifti_image, NiftiImageFree>;

struct CFree {
    void operator()(void* p) const { std::free(p); }
};

bool endsWith(const std::string& s, std::string_view suffix) {
    return s.size() >= suffix.size() &&
           s.compare(s.size() - suffix.size(), suffix.size(), suffix.data(), suffix.size()) == 0;
}

// ---- Reading: the file and the raw header -------------------------------------------------------

struct FileFacts {
    uint64_t size = 0;
    bool gzip = false;  // starts with the gzip magic bytes (whatever the name says)
};

FileFacts inspectFile(const fs::path& file) {
    const std::string name = toLower(file.filename().string());
    if (endsWith(name, ".hdr") || endsWith(name, ".img") || endsWith(name, ".hdr.gz") ||
        endsWith(name, ".img.gz")) {
        fail(file,
             "NIfTI .hdr/.img pairs are not supported (leapscope reads single-file .nii and "
             ".nii.gz; convert the pair, e.g. with nifti_tool -copy_image)");
    }
    if (!isNiftiFileName(file)) fail(file, "a NIfTI file's name must end in .nii or .nii.gz");
    std::error_code ec;
    const auto status = fs::status(file, ec);
    if (ec || !fs::exists(status)) fail(file, "file does not exist");
    if (fs::is_directory(status)) fail(file, "file is a folder, not a file");
    FileFacts facts;
    facts.size = fs::file_size(file, ec);
    if (ec) fail(file, "file cannot be read: " + ec.message());
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
    if (!f) fail(file, std::string("file cannot be opened: ") + std::strerror(errno));
    unsigned char magic[2] = {0, 0};
    facts.gzip = std::fread(magic, 1, 2, f.get()) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    return facts;
}

// The header fields leapscope checks, as the file has them (libnifti2 has swapped the bytes).
struct RawHeader {
    int version = 1;
    char magic[4] = {};
    int64_t dim[8] = {};
    int datatype = 0;
    double voxOffset = 0.0;
    double pixdim[8] = {};
    double quatern[3] = {}, qoffset[3] = {};
    double slope = 0.0, inter = 0.0;
    int qformCode = 0, sformCode = 0;
};

// nifti_1_header and nifti_2_header name their fields alike; only the types differ.
template <typename H>
RawHeader rawFrom(const H& h, int version) {
    RawHeader r;
    r.version = version;
    std::memcpy(r.magic, h.magic, 4);
    for (int i = 0; i < 8; ++i) {
        r.dim[i] = h.dim[i];
        r.pixdim[i] = h.pixdim[i];
    }
    r.datatype = h.datatype;
    r.voxOffset = double(h.vox_offset);
    r.quatern[0] = h.quatern_b, r.quatern[1] = h.quatern_c, r.quatern[2] = h.quatern_d;
    r.qoffset[0] = h.qoffset_x, r.qoffset[1] = h.qoffset_y, r.qoffset[2] = h.qoffset_z;
    r.slope = h.scl_slope;
    r.inter = h.scl_inter;
    r.qformCode = h.qform_code;
    r.sformCode = h.sform_code;
    return r;
}

[[noreturn]] void failNotNifti(const fs::path& file, const FileFacts& facts) {
    std::string why = "not a NIfTI file: it does not start with a NIfTI-1 or NIfTI-2 header";
    if (facts.gzip && !endsWith(toLower(file.filename().string()), ".gz")) {
        why += " (its content is gzip-compressed: name it .nii.gz)";
    } else if (!facts.gzip && facts.size < 348) {
        why += " (the file has only " + std::to_string(facts.size) + " bytes)";
    }
    fail(file, why);
}

RawHeader readRawHeader(const fs::path& file, const FileFacts& facts) {
    // nifti_read_header() tells the version (0: Analyze 7.5) but, unchecked, leaves a foreign
    // byte order unswapped; the version's own reader swaps.
    int version = -1;
    std::unique_ptr<void, CFree> probe(nifti_read_header(file.c_str(), &version, 0));
    if (!probe || version < 0 || version > 2) failNotNifti(file, facts);
    if (version == 0) {
        fail(file,
             "no NIfTI magic ('n+1' or 'n+2'): an Analyze 7.5 header, which has no "
             "orientation, is not supported");
    }
    int swapped = 0;
    std::unique_ptr<void, CFree> h(
        version == 1 ? static_cast<void*>(nifti_read_n1_hdr(file.c_str(), &swapped, 0))
                     : static_cast<void*>(nifti_read_n2_hdr(file.c_str(), &swapped, 0)));
    if (!h) failNotNifti(file, facts);
    RawHeader r = version == 1 ? rawFrom(*static_cast<nifti_1_header*>(h.get()), 1)
                               : rawFrom(*static_cast<nifti_2_header*>(h.get()), 2);
    const std::string magic(r.magic, strnlen(r.magic, 4));
    const std::string single = version == 1 ? "n+1" : "n+2";
    if (magic == (version == 1 ? "ni1" : "ni2")) {
        fail(file, "the header is the first half of a .hdr/.img pair (magic '" + magic +
                       "'), not a single-file NIfTI (magic '" + single + "')");
    }
    if (magic != single) {
        fail(file, "magic " + quoteForMessage(magic) + " is not NIfTI's '" + single + "'");
    }
    return r;
}

// ---- Reading: grid, datatype and bytes ----------------------------------------------------------

struct SourceType {
    int code;
    const char* name;
    int bytes;
    bool kept;  // read as is into a Volume of `volumeType`
    VoxelType volumeType;
};

const SourceType kSourceTypes[] = {
    {DT_UINT8, "uint8", 1, true, VoxelType::U8},
    {DT_UINT16, "uint16", 2, true, VoxelType::U16},
    {DT_INT16, "int16", 2, true, VoxelType::I16},
    {DT_FLOAT32, "float32", 4, true, VoxelType::F32},
    {DT_INT8, "int8", 1, false, VoxelType::I16},
    {DT_INT32, "int32", 4, false, VoxelType::F32},
    {DT_UINT32, "uint32", 4, false, VoxelType::F32},
    {DT_INT64, "int64", 8, false, VoxelType::F32},
    {DT_UINT64, "uint64", 8, false, VoxelType::F32},
    {DT_FLOAT64, "float64", 8, false, VoxelType::F32},
};

const SourceType& sourceType(const fs::path& file, int datatype) {
    for (const SourceType& t : kSourceTypes) {
        if (t.code == datatype) return t;
    }
    if (!nifti_is_valid_datatype(datatype)) {
        fail(file, "datatype " + std::to_string(datatype) + " is not a NIfTI datatype (" +
                       kSupportedTypes + ")");
    }
    std::string name = nifti_datatype_to_string(datatype);  // "NIFTI_TYPE_RGB24"
    if (name.rfind("NIFTI_TYPE_", 0) == 0) name = name.substr(11);
    fail(file, "datatype " + name + " (" + std::to_string(datatype) + ") is not supported (" +
                   kSupportedTypes + ")");
}

glm::i64vec3 checkDims(const fs::path& file, const RawHeader& r) {
    const int64_t n = r.dim[0];
    if (n == 1 || n == 2) {
        fail(file, "a " + std::to_string(n) + "-D image (dim[0] = " + std::to_string(n) +
                       "): leapscope reads 3-D volumes");
    }
    if (n < 3 || n > 7) {
        fail(file, "dim[0] = " + std::to_string(n) + " is not a dimension count (1 to 7)");
    }
    const glm::i64vec3 dims(r.dim[1], r.dim[2], r.dim[3]);
    checkSizes(file, "dimensions", dims);
    for (int a = 4; a <= n; ++a) {
        if (r.dim[a] != 1) {
            fail(file, "dimension " + std::to_string(a) + " has " + std::to_string(r.dim[a]) +
                           " entries (a time series or a vector image): leapscope reads one 3-D "
                           "volume, so dimensions 4 to 7 must be 1");
        }
    }
    return dims;
}

// Bytes of `dims` voxels of `elem` bytes, in 64 bits with overflow checks.
uint64_t dataBytes(const fs::path& file, const glm::i64vec3& dims, int elem) {
    uint64_t n = uint64_t(elem);
    for (int a = 0; a < 3; ++a) {
        if (__builtin_mul_overflow(n, uint64_t(dims[a]), &n) || n > uint64_t(INT64_MAX)) {
            fail(file, "dimensions " + std::to_string(dims.x) + " " + std::to_string(dims.y) + " " +
                           std::to_string(dims.z) + " of " + std::to_string(elem) +
                           "-byte voxels overflow a 64-bit byte count");
        }
    }
    return n;
}

uint64_t checkVoxOffset(const fs::path& file, const RawHeader& r) {
    const double minimum = r.version == 1 ? 348.0 : 540.0;
    const double v = r.voxOffset;
    if (!(v >= minimum && v <= 0x1p62 && v == std::floor(v))) {
        fail(file, "vox_offset " + formatDouble(v) + " must be a whole number of bytes, at least " +
                       formatDouble(minimum) + " (the header's size)");
    }
    return uint64_t(v);
}

// Before anything is allocated: a raw file holds exactly the header, extensions and data; a
// compressed one can at least inflate to that much.
void checkFileHolds(const fs::path& file, const FileFacts& facts, uint64_t offset, uint64_t bytes) {
    uint64_t need = 0;
    if (__builtin_add_overflow(offset, bytes, &need)) {
        fail(file, "vox_offset " + std::to_string(offset) + " plus " + std::to_string(bytes) +
                       " bytes of data overflow a 64-bit file size");
    }
    if (facts.gzip) {
        if ((need - 1) / kMaxDeflateRatio >= facts.size) {
            fail(file, std::to_string(facts.size) +
                           " bytes of compressed data cannot inflate to the " +
                           std::to_string(need) + " bytes the header describes");
        }
        return;
    }
    if (facts.size < offset) {
        fail(file, "data start at byte " + std::to_string(offset) +
                       " (vox_offset) but the file has only " + std::to_string(facts.size) +
                       " bytes");
    }
    if (facts.size - offset != bytes) {
        fail(file, "data needs " + std::to_string(bytes) + " bytes but the file has " +
                       std::to_string(facts.size - offset) + " after vox_offset " +
                       std::to_string(offset));
    }
}

NiftiImagePtr readImageInfo(const fs::path& file) {
    NiftiImagePtr nim(nifti_image_read(file.c_str(), 0));
    if (!nim) fail(file, "libnifti2 cannot read the header (it found it inconsistent)");
    return nim;
}

// ---- Reading: geometry --------------------------------------------------------------------------

// Voxel index to world: columns are the index axes (mm per voxel), t the position of voxel 0.
struct Affine {
    glm::dmat3 m{1.0};
    glm::dvec3 t{0.0};
};

void requireFinite(const fs::path& file, const char* what, std::initializer_list<double> values) {
    for (const double v : values) {
        if (!std::isfinite(v)) {
            fail(file, std::string(what) + " has a non-finite entry (NaN or Inf)");
        }
    }
}

Affine fromNifti(const nifti_dmat44& a) {
    Affine out;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) out.m[c][r] = a.m[r][c];
    }
    out.t = glm::dvec3(a.m[0][3], a.m[1][3], a.m[2][3]);
    return out;
}

void requirePixdim(const fs::path& file, const RawHeader& r, const char* use) {
    for (int a = 1; a <= 3; ++a) {
        if (!(std::isfinite(r.pixdim[a]) && r.pixdim[a] > 0.0)) {
            fail(file, "pixdim " + formatDouble(r.pixdim[1]) + " " + formatDouble(r.pixdim[2]) +
                           " " + formatDouble(r.pixdim[3]) + " must be positive (" + use + ")");
        }
    }
}

// The sform when its code is set, else the qform, else pixdim alone; in NIfTI's RAS, file units.
Affine chooseAffine(const fs::path& file, const RawHeader& r, const nifti_image& nim,
                    const char*& source, std::vector<std::string>& notes) {
    if (r.sformCode > 0) {
        source = "sform";
        const nifti_dmat44& s = nim.sto_xyz;
        for (int row = 0; row < 3; ++row) {
            requireFinite(file, "the sform", {s.m[row][0], s.m[row][1], s.m[row][2], s.m[row][3]});
        }
        return fromNifti(s);
    }
    if (r.qformCode > 0) {
        source = "qform";
        requireFinite(
            file, "the qform",
            {r.quatern[0], r.quatern[1], r.quatern[2], r.qoffset[0], r.qoffset[1], r.qoffset[2]});
        requirePixdim(file, r, "the qform's voxel size");
        return fromNifti(nim.qto_xyz);
    }
    source = "pixdim";
    requirePixdim(file, r, "the voxel size");
    notes.push_back(
        "the file has neither sform nor qform (both codes 0): voxels placed by pixdim "
        "alone, voxel (0, 0, 0) at the origin, axes as NIfTI's default RAS");
    Affine a;
    a.m = glm::dmat3(glm::dvec3(r.pixdim[1], 0, 0), glm::dvec3(0, r.pixdim[2], 0),
                     glm::dvec3(0, 0, r.pixdim[3]));
    return a;
}

// Millimetres per unit of xyzt_units' spatial part.
double millimetresPerUnit(const nifti_image& nim, std::vector<std::string>& notes) {
    switch (XYZT_TO_SPACE(nim.xyz_units)) {
        case NIFTI_UNITS_METER:
            notes.push_back("positions and spacing given in metres, converted to millimetres");
            return 1000.0;
        case NIFTI_UNITS_MM:
            return 1.0;
        case NIFTI_UNITS_MICRON:
            notes.push_back("positions and spacing given in micrometres, converted to millimetres");
            return 1e-3;
        default:
            notes.push_back("xyzt_units gives no spatial unit: millimetres assumed");
            return 1.0;
    }
}

// RAS (NIfTI) to LPS (leapscope, DICOM): x and y change sign, of the origin and of every axis.
Affine toLpsMillimetres(Affine a, double mmPerUnit) {
    const glm::dvec3 flip(-1.0, -1.0, 1.0);
    for (int c = 0; c < 3; ++c) a.m[c] = a.m[c] * flip * mmPerUnit;
    a.t = a.t * flip * mmPerUnit;
    return a;
}

// Where the volume goes: a grid (spacing, origin, rotation), or a sheared stack of slices.
struct Placement {
    glm::dvec3 spacing{1.0}, origin{0.0};
    glm::dmat3 direction{1.0};
    bool flipI = false;  // the voxels are reversed along i on load
    bool sheared = false;
    glm::dvec3 sliceStep{0.0};  // sheared: world step from one slice to the next
    double shear = 0.0;         // sheared: the largest cosine of k against i or j
};

glm::dmat3 nearestRotationOrReflection(const glm::dmat3& d) {
    nifti_dmat33 a;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) a.m[r][c] = d[c][r];
    }
    const nifti_dmat33 p = nifti_dmat33_polar(a);
    glm::dmat3 out;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) out[c][r] = p.m[r][c];
    }
    return out;
}

// Reversing the voxels along i moves voxel 0 to the far end of the i axis and turns the axis.
void reverseI(Placement& p, glm::dvec3& axisI, int64_t n, const char* source,
              std::vector<std::string>& notes) {
    p.origin += double(n - 1) * p.spacing.x * axisI;
    axisI = -axisI;
    p.flipI = true;
    notes.push_back(std::string("the ") + source +
                    " is left-handed (determinant < 0, as radiological storage is): the voxels "
                    "were reversed along i so that the grid's direction is a rotation; every "
                    "voxel keeps its world position");
}

Placement placeGrid(const fs::path& file, const Affine& a, const glm::i64vec3& dims,
                    const char* source, std::vector<std::string>& notes) {
    Placement p;
    glm::dmat3 d;
    for (int c = 0; c < 3; ++c) {
        p.spacing[c] = glm::length(a.m[c]);
        d[c] = a.m[c] / p.spacing[c];
    }
    checkSpacing(file, std::string(source) + " voxel spacing", p.spacing);
    p.origin = a.t;
    const double ij = std::abs(glm::dot(d[0], d[1]));
    const double k = std::max(std::abs(glm::dot(d[0], d[2])), std::abs(glm::dot(d[1], d[2])));
    if (ij > kOrthogonalCosine) {
        fail(file, std::string("the ") + source + "'s i and j axes are not orthogonal (cosine " +
                       formatDouble(ij) + "): leapscope cannot place such a grid");
    }
    if (k > kOrthogonalCosine) {
        // Slices of orthogonal rows and columns, stacked along a leaning k axis.
        d[1] = glm::normalize(d[1] - glm::dot(d[1], d[0]) * d[0]);
        p.sliceStep = a.m[2];
        if (glm::dot(p.sliceStep, glm::cross(d[0], d[1])) < 0.0) {
            reverseI(p, d[0], dims.x, source, notes);
        }
        p.sheared = true;
        p.shear = k;
        p.direction = glm::dmat3(d[0], d[1], glm::cross(d[0], d[1]));
        if (!(glm::dot(p.sliceStep, p.direction[2]) >= kMinSpacingMm)) {
            fail(file, std::string("the ") + source +
                           "'s k axis lies in the plane of its i and j "
                           "axes: the slices do not stack");
        }
        return p;
    }
    if (std::max(ij, k) > kRoundingCosine) {
        d = nearestRotationOrReflection(d);
        notes.push_back(std::string("the ") + source + "'s axes are not quite orthogonal " +
                        "(largest cosine " + formatDouble(std::max(ij, k)) +
                        "): taken as the nearest orthogonal axes");
    }
    if (glm::determinant(d) < 0.0) reverseI(p, d[0], dims.x, source, notes);
    p.direction = d;
    return p;
}

// ---- Reading: values ----------------------------------------------------------------------------

struct Scaling {
    bool apply = false;
    double slope = 1.0, inter = 0.0;
};

Scaling scalingOf(const fs::path& file, const RawHeader& r, std::vector<std::string>& notes) {
    if (r.slope == 0.0 || (r.slope == 1.0 && r.inter == 0.0)) return {};
    if (!std::isfinite(r.slope)) {
        notes.push_back("scl_slope " + formatDouble(r.slope) +
                        " is not finite: ignored, voxel values taken as stored");
        return {};
    }
    if (!std::isfinite(r.inter)) {
        fail(file, "scl_inter " + formatDouble(r.inter) + " is not finite (scl_slope " +
                       formatDouble(r.slope) + ")");
    }
    return {true, r.slope, r.inter};
}

template <typename S>
S load(const std::byte* p, int64_t i) {
    S s;
    std::memcpy(&s, p + size_t(i) * sizeof(S), sizeof(S));
    return s;
}

template <typename S>
double valueOf(S s, const Scaling& sc) {
    return sc.apply ? double(s) * sc.slope + sc.inter : double(s);
}

// True when every (scaled) value is an integer that D holds.
template <typename S, typename D>
bool allFit(const std::byte* src, int64_t n, const Scaling& sc) {
    const double lo = double(std::numeric_limits<D>::lowest());
    const double hi = double(std::numeric_limits<D>::max());
    for (int64_t i = 0; i < n; ++i) {
        const double v = valueOf(load<S>(src, i), sc);
        if (!(v >= lo && v <= hi && v == std::floor(v))) return false;
    }
    return true;
}

// Writes the (scaled) values as D; for float, returns how many were rounded (non-finite values
// stay non-finite for Volume::sanitize(): the conversion of a double beyond float's range is
// undefined, so it is spelled out).
template <typename S, typename D>
int64_t store(const std::byte* src, D* dst, int64_t n, const Scaling& sc) {
    int64_t rounded = 0;
    for (int64_t i = 0; i < n; ++i) {
        const S s = load<S>(src, i);
        const double v = valueOf(s, sc);
        if constexpr (std::is_same_v<D, float>) {
            constexpr double kMax = std::numeric_limits<float>::max();
            const float f = std::abs(v) <= kMax ? float(v)
                            : std::isnan(v)     ? std::numeric_limits<float>::quiet_NaN()
                            : v > 0.0           ? HUGE_VALF
                                                : -HUGE_VALF;
            // long double holds every int64, uint64 and double exactly.
            const long double exact = sc.apply ? (long double)v : (long double)s;
            // Beyond float's range is sanitize()'s to count, not rounding.
            rounded += std::isfinite(f) && (long double)f != exact;
            dst[i] = f;
        } else {
            dst[i] = D(v);
        }
    }
    return rounded;
}

template <typename F>
decltype(auto) dispatchSource(int datatype, F&& f) {
    switch (datatype) {
        case DT_UINT8:
            return f(uint8_t{});
        case DT_INT8:
            return f(int8_t{});
        case DT_UINT16:
            return f(uint16_t{});
        case DT_INT16:
            return f(int16_t{});
        case DT_UINT32:
            return f(uint32_t{});
        case DT_INT32:
            return f(int32_t{});
        case DT_UINT64:
            return f(uint64_t{});
        case DT_INT64:
            return f(int64_t{});
        case DT_FLOAT64:
            return f(double{});
        default:
            break;
    }
    return f(float{});
}

// The Volume type for the source's values: its own when it is one and nothing is scaled; for
// integer sources the own type, else int16, when every value is an integer that fits; else f32.
VoxelType outputType(const SourceType& t, const std::byte* src, int64_t n, const Scaling& sc) {
    if (t.kept && !sc.apply) return t.volumeType;
    return dispatchSource(t.code, [&](auto s) {
        using S = decltype(s);
        if constexpr (std::is_integral_v<S>) {
            if (t.kept) {
                const bool own = dispatchVoxelType(t.volumeType, [&](auto* d) {
                    return allFit<S, std::remove_pointer_t<decltype(d)>>(src, n, sc);
                });
                if (own) return t.volumeType;
            }
            if (allFit<S, int16_t>(src, n, sc)) return VoxelType::I16;
        }
        return VoxelType::F32;
    });
}

// ---- Reading: data ------------------------------------------------------------------------------

struct GzClose {
    void operator()(gzFile_s* f) const { gzclose(f); }
};

std::string gzProblem(gzFile f) {
    int err = Z_OK;
    const char* msg = gzerror(f, &err);
    return err == Z_ERRNO ? std::strerror(errno) : (msg && *msg ? msg : "unknown zlib error");
}

// Reads `bytes` data bytes from `offset` (of the inflated stream when compressed: zlib reads
// raw files as they are) into dst, and requires a compressed stream to end right there.
void readVoxelBytes(const fs::path& file, bool gzip, uint64_t offset, std::byte* dst,
                    uint64_t bytes) {
    std::unique_ptr<gzFile_s, GzClose> f(gzopen(file.c_str(), "rb"));
    if (!f) fail(file, std::string("file cannot be opened: ") + std::strerror(errno));
    gzbuffer(f.get(), 1u << 18);
    if (gzseek(f.get(), off_t(offset), SEEK_SET) != off_t(offset)) {
        fail(file, "cannot seek to the data at byte " + std::to_string(offset));
    }
    const char* what = gzip ? "compressed data" : "data";
    constexpr uint64_t kChunk = uint64_t(64) << 20;
    for (uint64_t done = 0; done < bytes;) {
        const int got = gzread(f.get(), dst + done, unsigned(std::min(kChunk, bytes - done)));
        if (got < 0) {
            fail(file, std::string(what) + " are corrupt after " + std::to_string(done) + " of " +
                           std::to_string(bytes) + " bytes (zlib: " + gzProblem(f.get()) + ")");
        }
        if (got == 0) {
            fail(file, std::string(what) + " end after " + std::to_string(done) + " of " +
                           std::to_string(bytes) + " bytes (truncated)");
        }
        done += uint64_t(got);
    }
    if (!gzip) return;  // the file's size was checked
    unsigned char extra = 0;
    const int got = gzread(f.get(), &extra, 1);
    int err = Z_OK;
    gzerror(f.get(), &err);
    if (got > 0) {
        fail(file, "compressed data hold more than the " + std::to_string(offset + bytes) +
                       " bytes the header describes");
    }
    if (got < 0 || err != Z_OK) {
        fail(file, "compressed data are corrupt or truncated at their end (zlib: " +
                       gzProblem(f.get()) + ")");
    }
}

Volume makeVolume(const fs::path& file, VoxelType type, const glm::i64vec3& dims,
                  const Placement& p) {
    try {
        // A sheared stack is placed by resampleSliceStack(); until then it sits axis-aligned.
        const glm::dvec3 spacing =
            p.sheared ? glm::dvec3(p.spacing.x, p.spacing.y, 1.0) : p.spacing;
        return Volume(type, dims, spacing, p.origin, p.sheared ? glm::dmat3(1.0) : p.direction);
    } catch (const std::invalid_argument& e) {
        fail(file, e.what());
    } catch (const std::bad_alloc&) {
        fail(file, "cannot allocate " +
                       std::to_string(dataBytes(file, dims, int(voxelTypeSize(type)))) +
                       " bytes for the voxels");
    }
}

void swapToNative(const nifti_image& nim, std::byte* p, uint64_t bytes, int elem) {
    if (elem > 1 && nim.byteorder != nifti_short_order()) {
        nifti_swap_Nbytes(int64_t(bytes / uint64_t(elem)), elem, p);
    }
}

std::string conversionNote(const SourceType& t, VoxelType out, int64_t rounded, const Scaling& sc) {
    std::string note;
    if (sc.apply) {
        note = "voxel values scaled by scl_slope " + formatDouble(sc.slope) + " and scl_inter " +
               formatDouble(sc.inter) + ", stored as " + voxelTypeName(out);
        if (out == t.volumeType && t.kept) note += " like the file";
        return note;
    }
    note = std::string(t.name) + " voxels stored as " + voxelTypeName(out);
    if (out != VoxelType::F32) return note + " (every value fits)";
    return note + (rounded > 0 ? " (" + std::to_string(rounded) + " values were rounded)"
                               : " (every value exactly)");
}

// The voxels as the file has them, converted and scaled as nifti.h says.
Volume loadVoxels(const fs::path& file, const nifti_image& nim, const SourceType& t,
                  uint64_t offset, const glm::i64vec3& dims, const Placement& p, const Scaling& sc,
                  bool gzip, std::vector<std::string>& notes) {
    const uint64_t bytes = dataBytes(file, dims, t.bytes);
    if (t.kept && !sc.apply) {
        Volume v = makeVolume(file, t.volumeType, dims, p);
        auto* dst = static_cast<std::byte*>(v.rawData());
        readVoxelBytes(file, gzip, offset, dst, bytes);
        swapToNative(nim, dst, bytes, t.bytes);
        return v;
    }
    std::vector<std::byte> src;
    try {
        src.resize(size_t(bytes));
    } catch (const std::bad_alloc&) {
        fail(file, "cannot allocate " + std::to_string(bytes) + " bytes for the voxels");
    }
    readVoxelBytes(file, gzip, offset, src.data(), bytes);
    swapToNative(nim, src.data(), bytes, t.bytes);
    const int64_t n = dims.x * dims.y * dims.z;
    const VoxelType out = outputType(t, src.data(), n, sc);
    Volume v = makeVolume(file, out, dims, p);
    const int64_t rounded = dispatchSource(t.code, [&](auto s) {
        return dispatchVoxelType(out, [&](auto* d) {
            using D = std::remove_pointer_t<decltype(d)>;
            return store<decltype(s), D>(src.data(), v.template data<D>(), n, sc);
        });
    });
    notes.push_back(conversionNote(t, out, rounded, sc));
    return v;
}

// A sheared stack of slices onto a regular grid.
Volume resampleNiftiShear(const fs::path& file, const Volume& slices, const Placement& p,
                          std::vector<std::string>& notes) {
    SliceStack stack;
    stack.row = p.direction[0];
    stack.col = p.direction[1];
    stack.pixelMm = glm::dvec2(p.spacing.x, p.spacing.y);
    const int64_t n = slices.dims().z;
    stack.corner.reserve(size_t(n));
    for (int64_t k = 0; k < n; ++k) stack.corner.push_back(p.origin + double(k) * p.sliceStep);
    return detail::resampleSheared(file, slices, stack, glm::dot(p.sliceStep, p.direction[2]),
                                   notes);
}

}  // namespace

bool isNiftiFileName(const fs::path& file) {
    const std::string name = toLower(file.filename().string());
    return endsWith(name, ".nii") || endsWith(name, ".nii.gz");
}

LoadedVolume readNifti(const fs::path& file) {
    setUpLibnifti();
    const FileFacts facts = inspectFile(file);
    const RawHeader raw = readRawHeader(file, facts);
    const glm::i64vec3 dims = checkDims(file, raw);
    const SourceType& type = sourceType(file, raw.datatype);
    const uint64_t offset = checkVoxOffset(file, raw);
    checkFileHolds(file, facts, offset, dataBytes(file, dims, type.bytes));
    checkedByteCount(file, dims, type.volumeType);
    const NiftiImagePtr nim = readImageInfo(file);

    LoadedVolume loaded;
    loaded.format = raw.version == 1 ? "NIfTI-1" : "NIfTI-2";
    const char* source = "";
    const Affine ras = chooseAffine(file, raw, *nim, source, loaded.notes);
    const Affine lps = toLpsMillimetres(ras, millimetresPerUnit(*nim, loaded.notes));
    const Placement p = placeGrid(file, lps, dims, source, loaded.notes);
    const Scaling sc = scalingOf(file, raw, loaded.notes);
    // Every header check is done and the file can hold the data: only now allocate.
    loaded.volume = loadVoxels(file, *nim, type, offset, dims, p, sc, facts.gzip, loaded.notes);
    if (p.flipI) flipAxes(loaded.volume, glm::bvec3(true, false, false));
    loaded.volume.sanitize();
    if (p.sheared) {
        // The resampled volume counts no sanitized voxels of its own: say it here.
        if (const int64_t n = loaded.volume.sanitizedVoxels(); n > 0) {
            loaded.notes.push_back(std::to_string(n) +
                                   " f32 voxels were not finite or beyond "
                                   "+-1e18 and were clamped before resampling");
        }
        loaded.volume = resampleNiftiShear(file, loaded.volume, p, loaded.notes);
    }
    return loaded;
}

Volume loadNifti(const fs::path& file) { return readNifti(file).volume; }

// ---- Writing ------------------------------------------------------------------------------------

namespace {

int datatypeOf(VoxelType type) {
    switch (type) {
        case VoxelType::U8:
            return DT_UINT8;
        case VoxelType::U16:
            return DT_UINT16;
        case VoxelType::I16:
            return DT_INT16;
        case VoxelType::F32:
            break;
    }
    return DT_FLOAT32;
}

// The volume's placement as NIfTI's voxel-to-RAS affine (LPS to RAS: x and y change sign).
nifti_dmat44 rasAffine(const GridPlacement& g) {
    nifti_dmat44 m{};
    const double sign[3] = {-1.0, -1.0, 1.0};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m.m[r][c] = sign[r] * g.direction[c][r] * g.spacing[c];
        m.m[r][3] = sign[r] * g.origin[r];
    }
    m.m[3][3] = 1.0;
    return m;
}

// The header bytes, the 4-byte extender saying "no extensions" included: NIfTI-1 unless an
// axis is longer than NIfTI-1's 16-bit dimensions hold.
std::string buildHeader(const Volume& volume, const fs::path& file, ByteOrder order) {
    const glm::i64vec3 n = volume.dims();
    const int version = std::max({n.x, n.y, n.z}) > 32767 ? 2 : 1;
    int64_t dims[8] = {3, n.x, n.y, n.z, 1, 1, 1, 1};
    NiftiImagePtr nim(nifti_make_new_nim(dims, datatypeOf(volume.type()), 0));
    if (!nim) fail(file, "libnifti2 cannot make a header");
    nim->nifti_type = version == 2 ? NIFTI_FTYPE_NIFTI2_1 : NIFTI_FTYPE_NIFTI1_1;
    nim->iname_offset = version == 2 ? 544 : 352;
    nim->dx = nim->pixdim[1] = volume.spacing().x;
    nim->dy = nim->pixdim[2] = volume.spacing().y;
    nim->dz = nim->pixdim[3] = volume.spacing().z;
    nim->xyz_units = NIFTI_UNITS_MM;
    nim->scl_slope = 1.0;
    nim->scl_inter = 0.0;
    nim->sto_xyz = nim->qto_xyz = rasAffine(volume.placement());
    nim->sform_code = nim->qform_code = NIFTI_XFORM_SCANNER_ANAT;
    double dx = 0.0, dy = 0.0, dz = 0.0;  // the spacing again
    nifti_dmat44_to_quatern(nim->qto_xyz, &nim->quatern_b, &nim->quatern_c, &nim->quatern_d,
                            &nim->qoffset_x, &nim->qoffset_y, &nim->qoffset_z, &dx, &dy, &dz,
                            &nim->qfac);
    std::snprintf(nim->descrip, sizeof(nim->descrip), "leapscope");
    const bool swap = order != nativeByteOrder();
    std::string bytes;
    if (version == 1) {
        nifti_1_header h;
        if (nifti_convert_nim2n1hdr(nim.get(), &h) != 0) {
            fail(file, "libnifti2 cannot make a header");
        }
        if (swap) swap_nifti_header(&h, 1);
        bytes.assign(reinterpret_cast<const char*>(&h), sizeof h);
    } else {
        nifti_2_header h;
        if (nifti_convert_nim2n2hdr(nim.get(), &h) != 0) {
            fail(file, "libnifti2 cannot make a header");
        }
        if (swap) swap_nifti_header(&h, 2);
        bytes.assign(reinterpret_cast<const char*>(&h), sizeof h);
    }
    return bytes + std::string(4, '\0');
}

// Raw bytes, or one gzip stream for header and data alike, into a staged file.
class NiftiSink {
  public:
    NiftiSink(StagedFile& out, bool gzip, int level) : out_(out), gzip_(gzip) {
        if (gzip_ && deflateInit2(&zs_, std::clamp(level, 1, 9), Z_DEFLATED, 15 + 16, 8,
                                  Z_DEFAULT_STRATEGY) != Z_OK) {
            fail(out.target(), "cannot start zlib");
        }
        if (gzip_) buf_.resize(size_t(1) << 20);
    }
    ~NiftiSink() {
        if (gzip_) deflateEnd(&zs_);
    }
    NiftiSink(const NiftiSink&) = delete;
    NiftiSink& operator=(const NiftiSink&) = delete;

    void write(const void* data, size_t n) {
        if (!gzip_) return out_.write(data, n);
        deflateAll(data, n, Z_NO_FLUSH);
    }
    void finish() {
        if (gzip_) deflateAll(nullptr, 0, Z_FINISH);
    }

  private:
    void deflateAll(const void* data, size_t n, int flush) {
        zs_.next_in = static_cast<Bytef*>(const_cast<void*>(data));
        zs_.avail_in = uInt(n);
        int ret = Z_OK;
        do {
            zs_.next_out = buf_.data();
            zs_.avail_out = uInt(buf_.size());
            ret = deflate(&zs_, flush);
            if (ret == Z_STREAM_ERROR) fail(out_.target(), "zlib compression failed");
            out_.write(buf_.data(), buf_.size() - zs_.avail_out);
        } while (zs_.avail_out == 0 || (flush == Z_FINISH && ret != Z_STREAM_END));
    }

    StagedFile& out_;
    bool gzip_;
    z_stream zs_{};
    std::vector<unsigned char> buf_;
};

void writeVoxels(NiftiSink& sink, const Volume& volume, ByteOrder order) {
    constexpr size_t kChunk = size_t(1) << 20;  // a multiple of every voxel size
    const int elem = int(voxelTypeSize(volume.type()));
    const bool swap = order != nativeByteOrder() && elem > 1;
    const auto* src = static_cast<const std::byte*>(volume.rawData());
    std::vector<std::byte> buf(swap ? kChunk : 0);
    for (uint64_t done = 0; done < volume.byteCount();) {
        const size_t n = size_t(std::min<uint64_t>(kChunk, volume.byteCount() - done));
        const std::byte* chunk = src + done;
        if (swap) {
            std::memcpy(buf.data(), chunk, n);
            nifti_swap_Nbytes(int64_t(n) / elem, elem, buf.data());
            chunk = buf.data();
        }
        sink.write(chunk, n);
        done += n;
    }
}

}  // namespace

void saveNifti(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options,
               OutputSet& outputs) {
    setUpLibnifti();
    if (volume.voxelCount() <= 0) fail(file, "cannot save an empty volume");
    if (!isNiftiFileName(file)) fail(file, "a NIfTI file's name must end in .nii or .nii.gz");
    const bool gzip = endsWith(toLower(file.filename().string()), ".gz");
    const std::string header = buildHeader(volume, file, options.byteOrder);
    StagedFile& out = outputs.stage(file);
    NiftiSink sink(out, gzip, options.compressionLevel);
    sink.write(header.data(), header.size());
    writeVoxels(sink, volume, options.byteOrder);
    sink.finish();
}

void saveNifti(const Volume& volume, const fs::path& file, const VolumeSaveOptions& options) {
    OutputSet outputs;
    saveNifti(volume, file, options, outputs);
    outputs.publish();
}

}  // namespace leapscope
