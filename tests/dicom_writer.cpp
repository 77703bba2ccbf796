#include "tests/dicom_writer.h"

#include <glm/geometric.hpp>

#include <gdcmAttribute.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageWriter.h>
#include <gdcmTrace.h>
#include <gdcmUIDGenerator.h>
#include <gdcmWriter.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <random>
#include <stdexcept>

namespace leapscope::test {

namespace {

gdcm::TransferSyntax::TSType syntaxOf(DicomEncoding e) {
    switch (e) {
        case DicomEncoding::ImplicitLittle:
            return gdcm::TransferSyntax::ImplicitVRLittleEndian;
        case DicomEncoding::ExplicitBig:
            return gdcm::TransferSyntax::ExplicitVRBigEndian;
        case DicomEncoding::Rle:
            return gdcm::TransferSyntax::RLELossless;
        case DicomEncoding::JpegLossless:
            return gdcm::TransferSyntax::JPEGLosslessProcess14_1;
        case DicomEncoding::ExplicitLittle:
            break;
    }
    return gdcm::TransferSyntax::ExplicitVRLittleEndian;
}

// Slice k's stored pixels (16-bit, signed or not).
std::vector<char> slicePixels(const Volume& v, int k, const DicomWriteOptions& o) {
    const glm::i64vec3 n = v.dims();
    std::vector<char> bytes(size_t(n.x * n.y * 2));
    const int shift = o.shiftPixels ? o.shiftPixels(k) : 0;
    const int64_t maxStored = (int64_t(1) << o.bitsStored) - 1;
    for (int64_t j = 0; j < n.y; ++j) {
        for (int64_t i = 0; i < n.x; ++i) {
            const int64_t src = std::clamp<int64_t>(i + shift, 0, n.x - 1);
            const double hu = v.value(src, j, k);
            int64_t stored = std::llround((hu - o.intercept) / o.slope);
            if (o.unsignedPixels) {
                stored = std::clamp<int64_t>(stored, 0, maxStored);
            } else {
                stored = std::clamp<int64_t>(stored, -(maxStored + 1) / 2, maxStored / 2);
            }
            const uint16_t u = uint16_t(stored & 0xffff);
            std::memcpy(&bytes[size_t(2 * (i + n.x * j))], &u, 2);
        }
    }
    return bytes;
}

template <uint16_t G, uint16_t E>
void setString(gdcm::DataSet& ds, const std::string& value) {
    gdcm::Attribute<G, E> a;
    a.SetValue(value.c_str());
    ds.Replace(a.GetAsDataElement());
}

void writeSlice(const Volume& v, int k, int instance, const glm::dvec3& position,
                const std::filesystem::path& file, const DicomWriteOptions& o,
                const std::string& studyUid) {
    gdcm::ImageWriter w;
    gdcm::Image& im = w.GetImage();
    im.SetNumberOfDimensions(2);
    im.SetDimension(0, unsigned(v.dims().x));
    im.SetDimension(1, unsigned(v.dims().y));
    gdcm::PixelFormat pf(o.unsignedPixels ? gdcm::PixelFormat::UINT16 : gdcm::PixelFormat::INT16);
    pf.SetBitsStored(uint16_t(o.bitsStored));
    pf.SetHighBit(uint16_t(o.bitsStored - 1));
    im.SetPixelFormat(pf);
    im.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
    im.SetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
    const glm::dvec3 row = v.direction()[0], col = v.direction()[1];
    const double cosines[6] = {row.x, row.y, row.z, col.x, col.y, col.z};
    im.SetDirectionCosines(cosines);
    im.SetOrigin(0, position.x);
    im.SetOrigin(1, position.y);
    im.SetOrigin(2, position.z);
    im.SetSpacing(0, v.spacing().x);
    im.SetSpacing(1, v.spacing().y);
    im.SetIntercept(o.intercept);
    im.SetSlope(o.slope);
    const std::vector<char> pixels = slicePixels(v, k, o);
    gdcm::DataElement data(gdcm::Tag(0x7fe0, 0x0010));
    data.SetByteValue(pixels.data(), uint32_t(pixels.size()));
    im.SetDataElement(data);

    gdcm::DataSet& ds = w.GetFile().GetDataSet();
    gdcm::UIDGenerator uid;
    setString<0x0008, 0x0016>(ds, "1.2.840.10008.5.1.4.1.1.2");  // CT Image Storage
    setString<0x0008, 0x0018>(ds, uid.Generate());
    setString<0x0020, 0x000d>(ds, studyUid);
    setString<0x0020, 0x000e>(ds, o.seriesUid);
    setString<0x0008, 0x0060>(ds, o.modality);
    setString<0x0008, 0x103e>(ds, o.description);
    gdcm::Attribute<0x0020, 0x0013> number;
    number.SetValue(instance);
    ds.Replace(number.GetAsDataElement());
    if (o.hasPadding) {
        gdcm::DataElement pad(gdcm::Tag(0x0028, 0x0120));
        const uint16_t p = uint16_t(o.paddingValue & 0xffff);
        pad.SetVR(o.unsignedPixels ? gdcm::VR::US : gdcm::VR::SS);
        pad.SetByteValue(reinterpret_cast<const char*>(&p), 2);
        ds.Replace(pad);
    }
    if (o.encoding != DicomEncoding::ExplicitLittle) {
        gdcm::ImageChangeTransferSyntax change;
        change.SetTransferSyntax(syntaxOf(o.encoding));
        change.SetInput(im);
        if (!change.Change()) throw std::runtime_error("GDCM could not change the transfer syntax");
        w.SetImage(change.GetOutput());
    }
    w.SetFileName(file.string().c_str());
    if (!w.Write()) throw std::runtime_error("GDCM could not write " + file.string());
}

}  // namespace

std::vector<std::filesystem::path> writeDicomSeries(const Volume& v,
                                                    const std::filesystem::path& dir,
                                                    const DicomWriteOptions& o) {
    gdcm::Trace::WarningOff();  // GDCM's chatter about tags it fills in itself
    std::filesystem::create_directories(dir);
    const int n = int(v.dims().z);
    std::vector<int> names(static_cast<size_t>(n));
    std::iota(names.begin(), names.end(), 0);
    if (o.shuffleNames) std::shuffle(names.begin(), names.end(), std::mt19937(20261217));
    gdcm::UIDGenerator uid;
    const std::string study = uid.Generate();
    const glm::dvec3 normal = v.direction()[2];
    std::vector<std::filesystem::path> files;
    for (int k = 0; k < n; ++k) {
        if (std::find(o.skipSlices.begin(), o.skipSlices.end(), k) != o.skipSlices.end()) continue;
        glm::dvec3 p = v.placement().indexToWorld(glm::dvec3(0, 0, k)) + double(k) * o.tiltShiftMm;
        if (!o.along.empty()) p = v.origin() + o.along[size_t(k)] * normal;
        const int instance = o.reverseInstances ? n - k : k + 1;
        const std::filesystem::path file = dir / ("IM" + std::to_string(1000 + names[size_t(k)]));
        writeSlice(v, k, instance, p, file, o, study);
        files.push_back(file);
    }
    return files;
}

void writeDicomMultiFrame(const Volume& v, const std::filesystem::path& file,
                          const DicomWriteOptions& o) {
    gdcm::Trace::WarningOff();
    gdcm::ImageWriter w;
    gdcm::Image& im = w.GetImage();
    im.SetNumberOfDimensions(3);
    for (int a = 0; a < 3; ++a) im.SetDimension(unsigned(a), unsigned(v.dims()[a]));
    im.SetPixelFormat(gdcm::PixelFormat(gdcm::PixelFormat::INT16));
    im.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
    im.SetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
    const glm::dvec3 row = v.direction()[0], col = v.direction()[1];
    const double cosines[6] = {row.x, row.y, row.z, col.x, col.y, col.z};
    im.SetDirectionCosines(cosines);
    for (int a = 0; a < 3; ++a) {
        im.SetOrigin(unsigned(a), v.origin()[a]);
        im.SetSpacing(unsigned(a), v.spacing()[a]);
    }
    im.SetIntercept(0.0);
    im.SetSlope(1.0);
    std::vector<char> pixels;
    for (int k = 0; k < int(v.dims().z); ++k) {
        const std::vector<char> slice = slicePixels(v, k, o);
        pixels.insert(pixels.end(), slice.begin(), slice.end());
    }
    gdcm::DataElement data(gdcm::Tag(0x7fe0, 0x0010));
    data.SetByteValue(pixels.data(), uint32_t(pixels.size()));
    im.SetDataElement(data);
    gdcm::DataSet& ds = w.GetFile().GetDataSet();
    gdcm::UIDGenerator uid;
    setString<0x0008, 0x0016>(ds, "1.2.840.10008.5.1.4.1.1.2.1");  // Enhanced CT Image Storage
    setString<0x0008, 0x0018>(ds, uid.Generate());
    setString<0x0020, 0x000d>(ds, uid.Generate());
    setString<0x0020, 0x000e>(ds, o.seriesUid);
    setString<0x0008, 0x0060>(ds, o.modality);
    w.SetFileName(file.string().c_str());
    if (!w.Write()) throw std::runtime_error("GDCM could not write " + file.string());
}

void writeDicomWithoutPixels(const std::filesystem::path& file) {
    gdcm::Writer w;
    gdcm::DataSet& ds = w.GetFile().GetDataSet();
    setString<0x0008, 0x0016>(ds, "1.2.840.10008.5.1.4.1.1.88.11");  // Basic Text SR
    gdcm::UIDGenerator uid;
    setString<0x0008, 0x0018>(ds, uid.Generate());
    setString<0x0020, 0x000e>(ds, uid.Generate());
    setString<0x0008, 0x0060>(ds, "SR");
    w.GetFile().GetHeader().SetDataSetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
    w.SetCheckFileMetaInformation(true);
    w.SetFileName(file.string().c_str());
    if (!w.Write()) throw std::runtime_error("GDCM could not write " + file.string());
}

void writeDicomColourSeries(const std::filesystem::path& dir, const std::string& seriesUid) {
    gdcm::Trace::WarningOff();
    std::filesystem::create_directories(dir);
    for (int k = 0; k < 2; ++k) {
        gdcm::ImageWriter w;
        gdcm::Image& im = w.GetImage();
        im.SetNumberOfDimensions(2);
        im.SetDimension(0, 4);
        im.SetDimension(1, 4);
        gdcm::PixelFormat pf(gdcm::PixelFormat::UINT8);
        pf.SetSamplesPerPixel(3);
        im.SetPixelFormat(pf);
        im.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::RGB);
        im.SetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
        im.SetOrigin(2, double(k));
        const std::vector<char> pixels(4 * 4 * 3, char(100));
        gdcm::DataElement data(gdcm::Tag(0x7fe0, 0x0010));
        data.SetByteValue(pixels.data(), uint32_t(pixels.size()));
        im.SetDataElement(data);
        gdcm::DataSet& ds = w.GetFile().GetDataSet();
        gdcm::UIDGenerator uid;
        setString<0x0008, 0x0016>(ds, "1.2.840.10008.5.1.4.1.1.7");  // Secondary Capture
        setString<0x0008, 0x0018>(ds, uid.Generate());
        setString<0x0020, 0x000e>(ds, seriesUid);
        setString<0x0008, 0x0060>(ds, "CT");
        const std::filesystem::path file = dir / ("RGB" + std::to_string(k));
        w.SetFileName(file.string().c_str());
        if (!w.Write()) throw std::runtime_error("GDCM could not write " + file.string());
    }
}

}  // namespace leapscope::test
