//! Every shader parses and validates with naga, and its structs have the layouts of
//! their Rust mirrors (no GPU needed).

use postgrasp::cost::gpu::layout;

fn module(src: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let m =
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("{e:?}"));
    (m, info)
}

/// (size, [(member name, offset)]) of a named struct.
fn layout_of(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let (_, ty) = m
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("struct {name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (
            *span,
            members
                .iter()
                .map(|mm| (mm.name.clone().unwrap_or_default(), mm.offset))
                .collect(),
        ),
        _ => panic!("{name} is not a struct"),
    }
}

fn offsets<const N: usize>(names: [&str; N], sizes: [u32; N]) -> Vec<(String, u32)> {
    let mut off = 0;
    names
        .iter()
        .zip(sizes)
        .map(|(n, s)| {
            let o = off;
            off += s;
            (n.to_string(), o)
        })
        .collect()
}

#[test]
fn shaders_parse_validate_and_match_the_rust_layouts() {
    let params = offsets(
        [
            "segments",
            "steps",
            "points",
            "n_obstacles",
            "delta",
            "result_offset",
            "frames",
            "profile",
            "obstacles_from",
            "obstacles_to",
            "frames_from",
            "frames_to",
        ],
        [4; 12],
    );
    let frame = offsets(
        ["first", "count", "_pad0", "_pad1", "bound"],
        [4, 4, 4, 4, 16],
    );
    let step = offsets(["cost", "colliding", "min_clearance", "first"], [4; 4]);
    let row = offsets(
        [
            "cost",
            "colliding",
            "min_clearance",
            "first_step",
            "first_index",
            "_pad0",
            "_pad1",
            "_pad2",
        ],
        [4; 8],
    );
    for (src, structs) in [
        (
            layout::SAMPLE_COST_WGSL,
            vec![
                ("Params", &params, 48usize),
                ("StepCost", &step, 16),
                ("FrameSpheres", &frame, 32),
                ("RowResult", &row, 32),
            ],
        ),
        (layout::TRANSPOSE_POSES_WGSL, vec![("Params", &params, 48)]),
    ] {
        let (m, _) = module(src);
        for (name, members, size) in structs {
            let (span, got) = layout_of(&m, name);
            assert_eq!(span as usize, size, "{name} size");
            assert_eq!(&got, members, "{name} members");
        }
    }
    assert_eq!(std::mem::size_of::<layout::Params>(), 48);
    assert_eq!(std::mem::size_of::<layout::StepCost>(), 16);
    assert_eq!(std::mem::size_of::<layout::RowResult>(), 32);
    assert_eq!(std::mem::size_of::<postgrasp::batch::PackedPoint>(), 16);
    assert_eq!(std::mem::size_of::<postgrasp::batch::PackedPlane>(), 16);
    assert_eq!(std::mem::size_of::<postgrasp::batch::ObstacleRange>(), 16);
    assert_eq!(std::mem::size_of::<postgrasp::batch::PackedPose>(), 48);
    assert_eq!(std::mem::size_of::<postgrasp::batch::FrameSpheres>(), 32);
}

#[test]
fn workgroup_sizes_are_read_from_the_shaders() {
    let w = layout::workgroup_size(layout::SAMPLE_COST_WGSL).unwrap();
    assert!(
        w.is_power_of_two(),
        "the tree reduction needs a power of two"
    );
    assert_eq!(
        layout::workgroup_size(layout::TRANSPOSE_POSES_WGSL).unwrap(),
        256
    );
    assert!(layout::workgroup_size("fn f() {}").is_err());
    // the sentinels agree
    let src = layout::SAMPLE_COST_WGSL;
    assert!(src.contains("const NONE: u32 = 0xffffffffu;"));
    assert!(src.contains("const NO_DISTANCE: f32 = 3.4028235e38;"));
    assert_eq!(layout::NONE, u32::MAX);
    assert_eq!(layout::NO_DISTANCE, 3.4028235e38_f32);
}

#[test]
fn the_direct_frame_size_is_one_constant() {
    assert!(layout::SAMPLE_COST_WGSL.contains(&format!(
        "const DIRECT_SPHERES: u32 = {}u;",
        postgrasp::batch::DIRECT_SPHERES
    )));
}

#[test]
fn every_shader_has_a_cpu_twin_of_its_name() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for e in std::fs::read_dir(root.join("shaders")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "wgsl") {
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            let twin = root.join("src/cost/reference").join(format!("{stem}.rs"));
            assert!(
                twin.is_file(),
                "{} has no twin {}",
                p.display(),
                twin.display()
            );
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(
                text.contains(&format!("src/cost/reference/{stem}.rs")),
                "{} names its twin",
                p.display()
            );
            n += 1;
        }
    }
    assert!(n >= 2);
}
