// Writing images: every format OpenImageIO writes comes out whole, and a write that cannot finish
// (a full disk) fails and leaves the old file as it was.
#include "renderer/image.h"
#include "renderer/util/file_error.h"
#include "tests/test_util.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <string>

namespace leapscope {
namespace {

namespace fs = std::filesystem;

Image gradientImage(int w, int h) {
    Image img;
    img.resize(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x)
            img.at(x, y) = glm::vec4(x / float(w), y / float(h), 0.5f, 1.0f);
    }
    return img;
}

const char* const kFormats[] = {".png", ".jpg", ".tif", ".exr", ".bmp", ".tga"};

TEST(ImageWrite, EveryFormatReadsBackWhole) {
    const fs::path dir = test::testDir();
    for (const char* ext : kFormats) {
        const fs::path p = dir / (std::string("image") + ext);
        writeImage(gradientImage(37, 21), p);
        auto in = OIIO::ImageInput::open(p.string());
        ASSERT_TRUE(in) << p << ": " << OIIO::geterror();
        EXPECT_EQ(in->spec().width, 37) << ext;
        EXPECT_EQ(in->spec().height, 21) << ext;
        std::vector<unsigned char> px(37 * 21 * size_t(in->spec().nchannels));
        EXPECT_TRUE(in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::UINT8, px.data()))
            << ext << ": " << in->geterror();
    }
}

// OpenImageIO's PNG writer reports success for a file a full disk cut short; writeImage must not.
TEST(ImageWrite, AFullDiskFailsAndKeepsTheOldFile) {
    const fs::path dir = test::testDir();
    for (const char* ext : kFormats) {
        const fs::path p = dir / (std::string("image") + ext);
        test::writeFile(p, "old");
        {
            const test::FileSizeLimit limit(512);  // far below any of these 256 x 256 images
            EXPECT_THROW(writeImage(gradientImage(256, 256), p), FileError) << ext;
        }
        EXPECT_EQ(test::readFile(p), "old") << ext;
    }
    EXPECT_EQ(test::listing(dir).size(), std::size(kFormats)) << "temporary files left behind";
}

TEST(ImageWrite, RefusesWhatItCannotWrite) {
    const fs::path dir = test::testDir();
    EXPECT_THROW(writeImage(Image{}, dir / "empty.png"), FileError);
    EXPECT_THROW(writeImage(gradientImage(4, 4), dir / "image.unknown-type"), FileError);
    EXPECT_THROW(checkImageWriter(dir / "image.unknown-type"), FileError);
    EXPECT_NO_THROW(checkImageWriter(dir / "image.png"));
    EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace leapscope
