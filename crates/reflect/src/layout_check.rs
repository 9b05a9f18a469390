//! Test support: every uniform struct is checked against naga's reflection of its WGSL,
//! member by member, names and offsets, and its size ([`assert_uniform_layout`]).

/// Size and (member, offset) list of struct `name` in WGSL `source`, as naga lays it out.
pub(crate) fn wgsl_layout(source: &str, name: &str) -> (usize, Vec<(String, u32)>) {
    let module = naga::front::wgsl::parse_str(source).expect("parses");
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("validates");
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name} is not a struct");
    };
    let offsets = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
        .collect();
    (*span as usize, offsets)
}

/// Asserts that Rust struct `$ty` (its fields listed in order) has the members, offsets and size
/// of WGSL struct `$name` in `$source`. Use it where the fields are visible.
macro_rules! assert_uniform_layout {
    ($ty:ty, $source:expr, $name:literal, [$($field:ident),* $(,)?]) => {{
        let (size, members) = $crate::layout_check::wgsl_layout($source, $name);
        let rust: Vec<(String, u32)> = vec![
            $((stringify!($field).to_string(), std::mem::offset_of!($ty, $field) as u32)),*
        ];
        assert_eq!(members, rust, "{} against WGSL {}", stringify!($ty), $name);
        assert_eq!(size, size_of::<$ty>(), "size of {} against WGSL {}", stringify!($ty), $name);
    }};
}
pub(crate) use assert_uniform_layout;
