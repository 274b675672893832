//! naga parses and validates every WGSL file (as composed into the modules the pipelines
//! compile), and the bindings and workgroup sizes the Rust side uses match the WGSL.
//! Needs no GPU.

use ommscope::gpu::scene_buffers::*;
use ommscope::gpu::shaders::{self, FILES, PROBE_WORKGROUP, TRACE_WORKGROUP};
use ommscope::gpu::trace::{BINDING_COUNTERS, BINDING_FRAME, BINDING_IMAGE};

fn validate(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name} does not parse:\n{}", e.emit_to_string(source)));
    // RAY_QUERY for the ray-query module (`trace_rq`), which only compiles on devices with
    // EXPERIMENTAL_RAY_QUERY; the other modules use nothing past the default capabilities.
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default() | naga::valid::Capabilities::RAY_QUERY,
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name} does not validate:\n{}", e.emit_to_string(source)));
    (module, info)
}

#[test]
fn every_composed_module_validates() {
    for (name, source) in shaders::modules() {
        validate(name, &source);
    }
}

#[test]
fn every_wgsl_file_is_listed_and_used() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src/gpu/shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(dir)
        .expect("shader folder")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = FILES.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed, "shaders::FILES must list every .wgsl file");
    let modules = shaders::modules();
    for (name, text) in FILES {
        let on_disk = std::fs::read_to_string(format!("{dir}/{name}")).expect("readable");
        assert_eq!(on_disk, text, "{name} is embedded as it is on disk");
        assert!(
            modules.iter().any(|(_, m)| m.contains(text)),
            "{name} is in no module, so naga never validates it"
        );
    }
}

#[test]
fn a_broken_shader_is_rejected() {
    // A wrong return type: the front end or the validator must refuse it.
    let broken = shaders::trace_module().replace("return best;", "return 1.0;");
    let refused = match naga::front::wgsl::parse_str(&broken) {
        Err(_) => true,
        Ok(module) => naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .is_err(),
    };
    assert!(refused);
}

fn binding_of(module: &naga::Module, name: &str) -> (u32, u32) {
    let var = module
        .global_variables
        .iter()
        .map(|(_, v)| v)
        .find(|v| v.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no global {name}"));
    let b = var.binding.as_ref().expect("bound");
    (b.group, b.binding)
}

#[test]
fn bindings_and_workgroup_sizes_match_the_rust_side() {
    let (trace, _) = validate("trace", &shaders::trace_module());
    for (name, expected) in [
        ("nodes", (0, BINDING_NODES)),
        ("triangles", (0, BINDING_TRIANGLES)),
        ("shades", (0, BINDING_SHADES)),
        ("materials", (0, BINDING_MATERIALS)),
        ("blob0", (0, BINDING_BLOB[0])),
        ("blob1", (0, BINDING_BLOB[1])),
        ("blob2", (0, BINDING_BLOB[2])),
        ("blob3", (0, BINDING_BLOB[3])),
        ("blob4", (0, BINDING_BLOB[4])),
        ("blob5", (0, BINDING_BLOB[5])),
        ("blob6", (0, BINDING_BLOB[6])),
        ("blob7", (0, BINDING_BLOB[7])),
        ("frame", (1, BINDING_FRAME)),
        ("image", (1, BINDING_IMAGE)),
        ("counters", (1, BINDING_COUNTERS)),
    ] {
        assert_eq!(binding_of(&trace, name), expected, "{name}");
    }
    assert_eq!(
        trace.entry_points[0].workgroup_size,
        [TRACE_WORKGROUP, TRACE_WORKGROUP, 1]
    );
    for (name, source) in [
        ("index_probe", shaders::index_probe_module()),
        ("alpha_probe", shaders::alpha_probe_module()),
        ("tree_probe", shaders::tree_probe_module()),
    ] {
        let (m, _) = validate(name, &source);
        assert_eq!(
            m.entry_points[0].workgroup_size,
            [PROBE_WORKGROUP, 1, 1],
            "{name}"
        );
    }
}

/// The WGSL struct layouts match the Rust `#[repr(C)]` sizes and field offsets.
#[test]
fn struct_layouts_match() {
    use ommscope::trace::layout::*;
    let (module, _) = validate("trace", &shaders::trace_module());
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let check = |name: &str, size: usize, offsets: &[(&str, usize)]| {
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no struct {name}"));
        assert_eq!(layouter[handle].size as usize, size, "size of {name}");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else {
            panic!("{name} is not a struct")
        };
        for (field, offset) in offsets {
            let m = members
                .iter()
                .find(|m| m.name.as_deref() == Some(field))
                .unwrap_or_else(|| panic!("{name}.{field}"));
            assert_eq!(m.offset as usize, *offset, "{name}.{field}");
        }
    };
    use std::mem::{offset_of, size_of};
    check(
        "Node",
        size_of::<GpuNode>(),
        &[
            ("first", offset_of!(GpuNode, first)),
            ("max", offset_of!(GpuNode, max)),
            ("count", offset_of!(GpuNode, count)),
        ],
    );
    check(
        "Triangle",
        size_of::<GpuTriangle>(),
        &[
            ("flags", offset_of!(GpuTriangle, flags)),
            ("e1", offset_of!(GpuTriangle, e1)),
            ("e2", offset_of!(GpuTriangle, e2)),
        ],
    );
    check(
        "Shade",
        size_of::<GpuShade>(),
        &[
            ("uv2", offset_of!(GpuShade, uv2)),
            ("material", offset_of!(GpuShade, material)),
            ("omm", offset_of!(GpuShade, omm)),
            ("normal", offset_of!(GpuShade, normal)),
        ],
    );
    check(
        "Material",
        size_of::<GpuMaterial>(),
        &[
            ("cutoff", offset_of!(GpuMaterial, cutoff)),
            ("alpha_offset", offset_of!(GpuMaterial, alpha_offset)),
            ("flags", offset_of!(GpuMaterial, flags)),
        ],
    );
    check(
        "Frame",
        size_of::<GpuFrame>(),
        &[
            ("corner", offset_of!(GpuFrame, corner)),
            ("du", offset_of!(GpuFrame, du)),
            ("to_sun", offset_of!(GpuFrame, to_sun)),
            ("ground", offset_of!(GpuFrame, ground)),
            ("ambient", offset_of!(GpuFrame, ambient)),
            ("map_table", offset_of!(GpuFrame, map_table)),
            ("overlay", offset_of!(GpuFrame, overlay)),
        ],
    );
    check(
        "TreeEntry",
        size_of::<GpuTreeEntry>(),
        &[
            ("nodes", offset_of!(GpuTreeEntry, nodes)),
            ("values", offset_of!(GpuTreeEntry, values)),
            ("directory", offset_of!(GpuTreeEntry, directory)),
            ("node_bits", offset_of!(GpuTreeEntry, node_bits)),
            ("ones", offset_of!(GpuTreeEntry, ones)),
            ("level", offset_of!(GpuTreeEntry, level)),
            ("bits_per_state", offset_of!(GpuTreeEntry, bits_per_state)),
            ("flags", offset_of!(GpuTreeEntry, flags)),
        ],
    );
    assert_eq!(size_of::<GpuTreeEntry>(), 4 * TREE_ENTRY_WORDS as usize);
}

/// Every method has its `METHOD_*` constant with its code, every encoding its `ENCODING_*`
/// constant with its index, and each tree layout's look-up appears in `omm_state` directly
/// behind its encoding's test (one pipeline per method: the others are dead code).
#[test]
fn method_constants_match_the_rust_codes() {
    use ommscope::trace::Method;
    use ommscope::trace::method::{ENCODINGS, Encoding, TreeLayout};
    let module = shaders::trace_module();
    let wgsl = |s: &str| s.to_uppercase().replace('-', "_");
    for m in Method::ALL {
        let line = format!("const METHOD_{}: u32 = {}u;", wgsl(&m.name()), m.code());
        assert!(module.contains(&line), "{line}");
    }
    let anyhit = shaders::ANYHIT;
    for e in ENCODINGS {
        let line = format!("const ENCODING_{}: u32 = {}u;", wgsl(&e.stem()), e.index());
        assert!(module.contains(&line), "{line}");
        let Encoding::Tree(layout) = e else { continue };
        let lookup = match layout {
            TreeLayout::Talk => "talk_state(",
            TreeLayout::LevelOrder => "level_order_state(",
            TreeLayout::ChildRank => "child_rank_state(",
        };
        let call = anyhit
            .find(&format!("return {lookup}"))
            .unwrap_or_else(|| panic!("omm_state calls {lookup}"));
        let guard = anyhit[..call]
            .rfind(&format!("if (encoding == ENCODING_{}) {{", wgsl(&e.stem())))
            .unwrap_or_else(|| panic!("{lookup} behind its encoding's test"));
        assert!(
            !anyhit[guard..call].contains('}'),
            "{lookup}: directly behind it"
        );
    }
}

/// No trace module reads a uniform buffer. Mesa 22.3's lavapipe inlines uniform values that
/// feed control flow and compiles a new shader variant for each new set of values; the frame
/// parameters change every frame (the camera), so a uniform `frame` cost a ~0.8 s compile inside
/// every frame's dispatch (docs/bimodal-frames.md). Per-frame data goes in read-only storage.
#[test]
fn no_trace_module_reads_a_uniform_buffer() {
    use ommscope::gpu::ray_query::trace_rq_module;
    let (trace, _) = validate("trace", &shaders::trace_module());
    let rq = naga::front::wgsl::parse_str(&trace_rq_module()).expect("the ray-query module parses");
    for (name, module) in [("trace", &trace), ("trace (ray query)", &rq)] {
        for (_, var) in module.global_variables.iter() {
            assert_ne!(
                var.space,
                naga::AddressSpace::Uniform,
                "{name}: global {:?} is a uniform buffer",
                var.name
            );
        }
        let frame = module
            .global_variables
            .iter()
            .map(|(_, v)| v)
            .find(|v| v.name.as_deref() == Some("frame"))
            .expect("a frame global");
        assert!(
            matches!(frame.space, naga::AddressSpace::Storage { access } if !access.contains(naga::StorageAccess::STORE)),
            "{name}: frame is {:?}, not read-only storage",
            frame.space
        );
    }
}
