#![no_main]

use libfuzzer_sys::fuzz_target;

// `.glb` bytes (or glTF JSON, which the same parser takes); external URIs are looked up
// beside the name, in the fuzzer's working directory, where nothing is.
fuzz_target!(|data: &[u8]| {
    unfold_fuzz::parse_and_check(data, unfold::mesh::Format::Gltf, "fuzz.glb");
});
