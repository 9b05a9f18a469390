//! The `floor_and_wall` example (two mirrors through the reflector set, MSAA 4, the depth
//! mask): each reflection changes only its own mirror's pixels. Without reflections the sky
//! and the boxes are the same image; with them, pixels change on the floor and on the wall,
//! and none in the sky above the wall.

#[allow(dead_code)]
#[path = "../examples/floor_and_wall.rs"]
mod floor_and_wall;

#[test]
fn each_mirror_changes_only_its_own_pixels() {
    let size = [256, 144];
    let plain = floor_and_wall::render(size, false).expect("render without reflections");
    let reflected = floor_and_wall::render(size, true).expect("render with reflections");
    let changed = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let (a, b) = (plain.get_pixel(x, y), reflected.get_pixel(x, y));
                a.0.iter().zip(b.0).any(|(p, q)| p.abs_diff(q) > 2)
            })
            .count()
    };
    // The sky: the top quarter, above the wall's top edge (at about 30% of the height).
    let sky = changed(0, 0, size[0], size[1] / 4);
    // The wall: its rectangle above the floor's horizon (at 46% of the height), where the
    // boxes in front are not mirrors and the wall shows the mirrored boxes and floor.
    let wall = changed(
        size[0] * 30 / 100,
        size[1] * 30 / 100,
        size[0] * 60 / 100,
        size[1] * 45 / 100,
    );
    // The floor in front of the boxes.
    let floor = changed(0, size[1] * 70 / 100, size[0], size[1]);
    eprintln!("changed pixels: sky {sky}, wall {wall}, floor {floor}");
    assert_eq!(sky, 0, "the reflections changed the sky");
    assert!(
        wall > 100,
        "the wall mirror shows nothing: {wall} pixels changed"
    );
    assert!(
        floor > 1000,
        "the floor shows nothing: {floor} pixels changed"
    );
}
