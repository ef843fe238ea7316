//! CPU-only: every WGSL module composes and passes naga's parser and validator (as vello does),
//! so a shader error fails here with a line number, without any GPU.
#![allow(clippy::unwrap_used)]

use isovox_gpu::shader::{MODULES, compose};

#[test]
fn every_shader_parses_and_validates_with_naga() {
    for (name, _) in MODULES {
        let src = compose(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        let mut v = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        );
        v.validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    }
}

#[test]
fn shared_modules_are_included_once() {
    let src = compose("eval").unwrap();
    assert_eq!(src.matches("// ---- module model ----").count(), 1);
    assert_eq!(src.matches("// ---- module spline ----").count(), 1);
    assert!(src.find("module model").unwrap() < src.find("module spline").unwrap());
}
