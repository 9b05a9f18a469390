//! Several reflectors in one frame (issue 13): a floor and a wall mirror each show a marker's
//! mirror image where the plane puts it; a reflector out of view costs no pass and changes no
//! pixel; with several reflectors culling still changes no pixel; the cap draws the largest.

mod common;

use common::*;
use glam::Vec3;
use glossy_reflect::{Attenuation, GlossySettings, PlaneOrientation, ReflectionModel};
use glossy_renderer::{Mode, RenderOptions};
use glossy_scene::{Mesh, Plane, Reflector, Scene};

/// The wall mirror's plane: z = WALL_Z, facing +z (towards the camera).
const WALL_Z: f32 = -8.0;

/// A marker's centre: in front of the wall and above the floor, off the view's axis so that
/// it and its two mirror images lie apart on screen.
const MARKER: Vec3 = Vec3::new(1.2, 0.9, -4.0);

fn camera() -> glossy_scene::NamedView {
    view(Vec3::new(-0.4, 1.65, 0.5), Vec3::new(0.6, 0.4, -6.0))
}

/// A black quad in the plane z = `z` facing `facing_z` (+1 or -1), 40 m wide, 10 m tall.
fn wall(z: f32, facing_z: f32, material: usize) -> Mesh {
    let mut mesh = Mesh::new("wall", material);
    let normal = Vec3::Z * facing_z;
    let corners = [(-20.0, 0.0), (20.0, 0.0), (20.0, 10.0), (-20.0, 10.0)];
    for (x, y) in corners {
        mesh.push_vertex(Vec3::new(x, y, z), normal, [0.0; 2]);
    }
    if facing_z > 0.0 {
        mesh.push_triangle(0, 1, 2);
        mesh.push_triangle(0, 2, 3);
    } else {
        mesh.push_triangle(0, 2, 1);
        mesh.push_triangle(0, 3, 2);
    }
    mesh
}

/// The box scene's black floor (reflector 0) and white marker, a black wall mirror at
/// z = WALL_Z (reflector 1), and with `behind_camera` a third black mirror at z = 5 facing the
/// camera from behind it.
fn scene(marker: bool, behind_camera: bool) -> Scene {
    let half = Vec3::splat(0.08);
    let boxes: Vec<_> = if marker {
        vec![(MARKER - half, MARKER + half, [1.0; 3])]
    } else {
        Vec::new()
    };
    let mut scene = box_scene(&boxes, vec![camera()]);
    let mut add_mirror = |z: f32, facing_z: f32| {
        scene.meshes.push(wall(z, facing_z, 0));
        scene.reflectors.push(Reflector {
            plane: Plane::from_point_normal(Vec3::new(0.0, 0.0, z), Vec3::Z * facing_z)
                .expect("plane"),
            mesh: scene.meshes.len() - 1,
        });
    };
    add_mirror(WALL_Z, 1.0);
    if behind_camera {
        add_mirror(5.0, -1.0);
    }
    scene.validate().expect("valid scene");
    scene
}

fn mirror() -> RenderOptions {
    RenderOptions {
        mode: Mode::Mirror,
        ..RenderOptions::default()
    }
}

#[test]
fn a_floor_and_a_wall_mirror_both_show_the_marker_where_their_planes_put_it() {
    let view = camera();
    let in_floor = Vec3::new(MARKER.x, -MARKER.y, MARKER.z);
    let in_wall = Vec3::new(MARKER.x, MARKER.y, 2.0 * WALL_Z - MARKER.z);
    let points = [MARKER, in_floor, in_wall].map(|p| project(&view, SIZE, p));
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            assert!(
                (a[0] - b[0]).hypot(a[1] - b[1]) > 24.0,
                "test setup: images overlap {points:?}"
            );
        }
        assert!(
            a[0] > 8.0 && a[1] > 8.0 && a[0] < SIZE[0] as f32 - 8.0 && a[1] < SIZE[1] as f32 - 8.0,
            "test setup: {a:?} off screen"
        );
    }
    let (image, report) = render(&scene(true, false), &view, SIZE, &mirror());
    let drawn: Vec<usize> = report.reflectors.iter().map(|r| r.index).collect();
    assert_eq!(drawn.len(), 2, "{:?}", report.reflectors);
    for (name, expected) in [("floor", points[1]), ("wall", points[2])] {
        let found = bright_centroid(&image, expected, 10.0, 0.5).unwrap_or_else(|| {
            image.save(failure_dir().join("two_reflectors.png")).ok();
            panic!("no marker image in the {name} near {expected:?}")
        });
        let error = (found[0] - expected[0]).hypot(found[1] - expected[1]);
        assert!(
            error <= 2.0,
            "{name}: marker image at {found:?}, expected {expected:?} ({error:.2} px)"
        );
    }
    // Each reflector has its own stencil reference.
    let mut references: Vec<u32> = report
        .reflectors
        .iter()
        .map(|r| r.stencil_reference)
        .collect();
    references.sort_unstable();
    assert_eq!(references, [1, 2]);
}

#[test]
fn a_reflector_behind_the_camera_records_no_pass_and_changes_nothing() {
    let view = camera();
    for options in [mirror(), RenderOptions::default()] {
        let (with, report) = render(&scene(true, true), &view, SIZE, &options);
        let (without, _) = render(&scene(true, false), &view, SIZE, &options);
        assert_eq!(report.reflectors.len(), 2, "{:?}", report.reflectors);
        assert!(report.reflectors.iter().all(|r| r.index != 2));
        assert_eq!(report.reflectors_skipped.hidden, 1);
        let differing = with
            .pixels()
            .zip(without.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            differing,
            0,
            "{}: the hidden mirror changed pixels",
            options.mode.name()
        );
    }
}

#[test]
fn with_several_reflectors_culling_changes_no_pixel() {
    let view = camera();
    let paper = GlossySettings {
        model: ReflectionModel::Paper,
        attenuation: Attenuation::Planes {
            count: 64,
            orientation: PlaneOrientation::Tilted,
        },
        ..GlossySettings::default()
    };
    let scene = scene(true, true);
    for glossy in [GlossySettings::default(), GlossySettings::ggx(0.3), paper] {
        let on = RenderOptions {
            glossy,
            ..RenderOptions::default()
        };
        let off = RenderOptions {
            culling: false,
            ..on
        };
        let (image_on, report_on) = render(&scene, &view, SIZE, &on);
        let (image_off, report_off) = render(&scene, &view, SIZE, &off);
        assert_eq!(report_off.reflectors.len(), 3);
        assert_eq!(report_on.reflectors.len(), 2);
        let differing = image_on
            .pixels()
            .zip(image_off.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            differing, 0,
            "{glossy:?}: {differing} pixels differ with culling"
        );
    }
}

#[test]
fn the_cap_draws_the_largest_reflectors_on_screen_and_counts_the_rest() {
    let view = camera();
    let capped = RenderOptions {
        max_reflectors: 1,
        ..mirror()
    };
    let (_, report) = render(&scene(true, true), &view, SIZE, &capped);
    assert_eq!(report.reflectors.len(), 1);
    let (_, all) = render(&scene(true, true), &view, SIZE, &mirror());
    let largest = all
        .reflectors
        .iter()
        .max_by(|a, b| a.screen_fraction.total_cmp(&b.screen_fraction))
        .expect("reflectors");
    assert_eq!(report.reflectors[0].index, largest.index);
    assert_eq!(report.reflectors_skipped.over_cap, 1);
    assert_eq!(report.reflectors_skipped.hidden, 1);
    // Switched off, the floor is a plain surface: only the wall reflects.
    let no_floor = RenderOptions {
        disabled_reflectors: 1,
        ..mirror()
    };
    let (_, report) = render(&scene(true, true), &view, SIZE, &no_floor);
    let drawn: Vec<usize> = report.reflectors.iter().map(|r| r.index).collect();
    assert_eq!(drawn, [1]);
    assert_eq!(report.reflectors_skipped.disabled, 1);
}
