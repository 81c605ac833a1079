// robomimic HDF5 import (record/src/robomimic.cpp). import_robomimic reads the file in a
// worker process first (HDF5 itself crashes on some malformed files), then here: this process
// must never crash, whatever the file.

#include "cubedagger/record/robomimic.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cubedagger::fuzz::TempFile file(data, size, ".hdf5");
  if (!file.ok()) return 0;
  cubedagger::fuzz::expect_clean([&] {
    const cubedagger::record::ImportedDemos demos =
        cubedagger::record::import_robomimic(file.path());
    (void)demos.to_dataset();
  });
  return 0;
}
