#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    unfold_fuzz::parse_and_check(data, unfold::mesh::Format::Obj, "fuzz.obj");
});
