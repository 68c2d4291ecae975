// .lsfw weights files through decode_weights_file, the reader under Shader::load and
// Shader::from_bytes: the preamble, the JSON header, the model config and its validation, the
// tensor table and the tensors. The trailing checksum is resealed first (weights_fixtures.h),
// so mutations reach the checks behind it, as a hostile file with a forged checksum does.
#include "fuzz_util.h"
#include "model/weights_file.h"
#include "weights_fixtures.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<uint8_t> bytes(data, data + size);
    if (bytes.size() >= 8) bytes = lsf::test::reseal(std::move(bytes));
    lsf::fuzz::load_or_reject([&] { lsf::decode_weights_file(bytes, "in.lsfw"); });
    return 0;
}
