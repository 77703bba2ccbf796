# Synthetic volumes and volume-file loaders.
add_library(leapscope_datasets STATIC
  volume_io.cpp
  detail/child_process.cpp
  detail/io_common.cpp
  detail/resample.cpp
  dicom.cpp
  dicom_series.cpp
  nrrd.cpp
  nifti.cpp
  metaimage.cpp
  synthetic.cpp
  colon.cpp
  fields.cpp
  colon_cache.cpp
)
target_link_libraries(leapscope_datasets PUBLIC leapscope_renderer PRIVATE TBB::tbb ZLIB::ZLIB nlohmann_json::nlohmann_json leapscope_gdcm leapscope_nifti)
