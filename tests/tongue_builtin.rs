//! The built-in procedural tongue database written and read back.

use innermouth::db::{Database, LayerKind};
use innermouth::tongue::procedural::{
    all_groups, write_database, Group, TongueStyle, FRAMES_PER_GROUP,
};

fn top_row(img: &image::ImageBuffer<image::Rgba<u8>, &[u8]>) -> Option<u32> {
    (0..img.height()).find(|&y| (0..img.width()).any(|x| img.get_pixel(x, y)[3] > 128))
}

#[test]
fn groups_are_written_with_metadata_and_animate() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tongue.imdb");
    let groups: Vec<Group> = ["D,A(te),B(ta)", "C(pe),A(re),D", "D,B(ja)"]
        .iter()
        .map(|n| Group::parse(n).unwrap())
        .collect();
    let mut seen = Vec::new();
    let summary = write_database(&path, &groups, &TongueStyle::default(), |d, t| {
        seen.push((d, t))
    })
    .unwrap();
    assert_eq!(summary.entries, 3 * FRAMES_PER_GROUP);
    assert_eq!(seen, vec![(1, 3), (2, 3), (3, 3)]);
    let db = Database::open(&path).unwrap();
    db.verify().unwrap();
    assert_eq!(
        db.stats().groups,
        vec!["D,A(te),B(ta)", "C(pe),A(re),D", "D,B(ja)"]
    );
    for (i, e) in db.entries().iter().enumerate() {
        assert_eq!(e.kind, LayerKind::TongueRgba);
        assert_eq!(e.group_index, Some((i % FRAMES_PER_GROUP) as u32));
        assert_eq!(e.person, "builtin");
    }
    // each group starts and ends low (hidden), and rises in between
    for g in 0..3 {
        let first = top_row(&db.rgba(g * FRAMES_PER_GROUP).unwrap()).unwrap();
        let last = top_row(
            &db.rgba(g * FRAMES_PER_GROUP + FRAMES_PER_GROUP - 1)
                .unwrap(),
        )
        .unwrap();
        let highest = (0..FRAMES_PER_GROUP)
            .map(|k| top_row(&db.rgba(g * FRAMES_PER_GROUP + k).unwrap()).unwrap())
            .min()
            .unwrap();
        assert!(first > 160 && last > 160, "group {g}: {first} {last}");
        assert!(highest < 100, "group {g} never shows the tongue: {highest}");
    }
}

#[test]
fn brightness_and_colour_change_the_pixels_and_are_validated() {
    let dir = tempfile::tempdir().unwrap();
    let g = vec![all_groups()[0].clone()];
    let mean = |style: &TongueStyle, name: &str| {
        let p = dir.path().join(name);
        write_database(&p, &g, style, |_, _| {}).unwrap();
        let db = Database::open(&p).unwrap();
        let img = db.rgba(FRAMES_PER_GROUP / 2).unwrap();
        let (mut s, mut n) = (0u64, 0u64);
        for p in img.pixels().filter(|p| p[3] == 255) {
            s += u64::from(p[0]) + u64::from(p[1]) + u64::from(p[2]);
            n += 1;
        }
        s as f64 / n as f64
    };
    let base = mean(&TongueStyle::default(), "a.imdb");
    let bright = mean(
        &TongueStyle {
            brightness: 1.4,
            ..TongueStyle::default()
        },
        "b.imdb",
    );
    assert!(bright > base * 1.1, "{bright} vs {base}");
    let bad = TongueStyle {
        specular: 2.0,
        ..TongueStyle::default()
    };
    let p = dir.path().join("bad.imdb");
    assert!(write_database(&p, &g, &bad, |_, _| {}).is_err());
    assert!(!p.exists());
}
