//! The `.imdb` format: round trip, corruption, truncation, foreign files,
//! failing disks and atomicity.

use std::io::{Cursor, Seek, SeekFrom, Write};

use innermouth::db::{Database, DbWriter, Entry, LayerKind, SourceFrame};
use innermouth::raster::Point;
use innermouth::Error;
use proptest::prelude::*;

fn pixels(kind: LayerKind, w: u32, h: u32, seed: u32) -> Vec<u8> {
    let n = (w * h) as usize * kind.channels();
    (0..n)
        .map(|i| ((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 13) as u8)
        .collect()
}

fn sample_entries() -> Vec<(Entry, Vec<u8>)> {
    let mut out = Vec::new();
    for (i, kind) in LayerKind::ALL.into_iter().enumerate() {
        let mut e = Entry::new(kind, format!("person{}", i % 2));
        e.width = 7 + i as u32;
        e.height = 5;
        if i % 2 == 0 {
            e.source = Some(SourceFrame {
                video: "clip.mp4".into(),
                frame: 10 * i as u32,
            });
            e.group = Some("D,A(te),B(ta)".into());
            e.group_index = Some(i as u32);
        } else {
            e.opening_px = Some(i as f32 * 1.5);
            e.landmarks = vec![Point::new(1.5, 2.25), Point::new(-3.0, 100.0)];
        }
        let px = pixels(kind, e.width, e.height, i as u32);
        out.push((e, px));
    }
    out
}

fn write_sample(path: &std::path::Path) -> Vec<(Entry, Vec<u8>)> {
    let entries = sample_entries();
    let mut w = DbWriter::create(path, "test database").unwrap();
    for (e, px) in &entries {
        w.push(e.clone(), px).unwrap();
    }
    let summary = w.finish().unwrap();
    assert_eq!(summary.entries, entries.len());
    assert_eq!(summary.file_len, std::fs::metadata(path).unwrap().len());
    entries
}

#[test]
fn round_trip_keeps_metadata_and_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    let entries = write_sample(&path);
    let db = Database::open(&path).unwrap();
    assert_eq!(db.description(), "test database");
    assert_eq!(db.len(), entries.len());
    for (i, (e, px)) in entries.iter().enumerate() {
        assert_eq!(db.entry(i).unwrap(), e);
        assert_eq!(db.pixels(i).unwrap(), &px[..]);
        // second access: the remembered checksum result
        assert_eq!(db.pixels(i).unwrap(), &px[..]);
    }
    db.verify().unwrap();
    // only the final file is left in the directory
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let stats = db.stats();
    assert_eq!(
        stats.persons,
        vec![("person0".into(), 2), ("person1".into(), 2)]
    );
    assert_eq!(stats.groups, vec!["D,A(te),B(ta)".to_string()]);
}

#[test]
fn typed_views_check_channels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    let entries = write_sample(&path);
    let db = Database::open(&path).unwrap();
    let rgb = db.rgb(0).unwrap();
    assert_eq!((rgb.width(), rgb.height()), (entries[0].0.width, 5));
    assert!(db.rgba(0).is_err());
    assert!(db.rgb(1).is_err());
    let rgba = db.rgba(3).unwrap();
    assert_eq!(rgba.as_raw().len(), entries[3].1.len());
    let opaque = db.to_rgba(0).unwrap();
    assert!(opaque.pixels().all(|p| p[3] == 255));
    assert_eq!(opaque.get_pixel(1, 0)[0], entries[0].1[3]);
    assert!(db.entry(99).is_err());
    assert!(db.pixels(99).is_err());
}

#[test]
fn images_are_aligned_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    let entries = write_sample(&path);
    let bytes = std::fs::read(&path).unwrap();
    // first image at 4096, next at the next multiple of 64
    let first = &entries[0].1;
    assert_eq!(&bytes[4096..4096 + first.len()], &first[..]);
    let second_at = (4096 + first.len()).div_ceil(64) * 64;
    assert_eq!(
        &bytes[second_at..second_at + entries[1].1.len()],
        &entries[1].1[..]
    );
}

fn expect_err_naming_file(path: &std::path::Path, err: Error, needle: &str) {
    let msg = err.to_string();
    assert!(
        msg.contains(&path.display().to_string()),
        "error does not name the file: {msg}"
    );
    assert!(msg.contains(needle), "error {msg:?} lacks {needle:?}");
}

#[test]
fn flipped_byte_anywhere_is_detected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    let entries = write_sample(&path);
    let good = std::fs::read(&path).unwrap();
    // every byte of the header, of every image and of the metadata (the
    // alignment padding between images carries no data and is not checked)
    let meta_start = meta_offset(&good) as usize;
    let mut positions: Vec<usize> = (0..64).collect();
    let mut at = 4096;
    for (_, px) in &entries {
        positions.extend(at..at + px.len());
        at = (at + px.len()).div_ceil(64) * 64;
    }
    positions.extend(meta_start..good.len());
    for pos in positions {
        let mut bad = good.clone();
        bad[pos] ^= 0x40;
        std::fs::write(&path, &bad).unwrap();
        match Database::open(&path) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&path.display().to_string()), "{msg}");
            }
            Ok(db) => {
                // header and metadata are checked at open, so this is a pixel
                let err = db
                    .verify()
                    .expect_err(&format!("byte {pos} flipped undetected"));
                expect_err_naming_file(&path, err, "checksum mismatch in image");
                // the damaged image is refused on every access
                let bad_image = (0..db.len()).find(|&i| db.pixels(i).is_err()).unwrap();
                assert!(db.pixels(bad_image).is_err());
            }
        }
    }
}

fn meta_offset(file: &[u8]) -> u64 {
    u64::from_le_bytes(file[32..40].try_into().unwrap())
}

#[test]
fn pixel_damage_is_found_lazily_without_failing_open() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    let entries = write_sample(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[4096 + 3] ^= 1; // inside image 0
    std::fs::write(&path, &bytes).unwrap();
    let db = Database::open(&path).unwrap();
    expect_err_naming_file(&path, db.pixels(0).unwrap_err(), "image 0");
    assert_eq!(db.pixels(1).unwrap(), &entries[1].1[..]);
    assert!(db.rgb(0).is_err());
    assert!(db.to_rgba(0).is_err());
}

#[test]
fn truncation_at_any_length_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    write_sample(&path);
    let good = std::fs::read(&path).unwrap();
    for len in (0..good.len())
        .step_by(37)
        .chain([good.len() - 1, 63, 64, 8, 7])
    {
        std::fs::write(&path, &good[..len]).unwrap();
        let err = Database::open(&path).expect_err(&format!("truncated to {len} opened"));
        let msg = err.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(
            msg.contains("truncated") || msg.contains("not an innermouth database"),
            "{len}: {msg}"
        );
    }
    let mut longer = good.clone();
    longer.extend_from_slice(b"junk");
    std::fs::write(&path, &longer).unwrap();
    expect_err_naming_file(&path, Database::open(&path).unwrap_err(), "trailing bytes");
}

#[test]
fn foreign_and_future_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.imdb");
    let img = innermouth::raster::RgbImage::new(4, 4);
    img.save_with_format(&png, image::ImageFormat::Png).unwrap();
    expect_err_naming_file(
        &png,
        Database::open(&png).unwrap_err(),
        "not an innermouth database",
    );

    let path = dir.path().join("t.imdb");
    write_sample(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[8] = 2; // version 2
    std::fs::write(&path, &bytes).unwrap();
    expect_err_naming_file(
        &path,
        Database::open(&path).unwrap_err(),
        "format version 2",
    );

    let missing = dir.path().join("none.imdb");
    expect_err_naming_file(&missing, Database::open(&missing).unwrap_err(), "opening");
}

/// A sink that fails with "no space left on device" after `room` bytes.
#[derive(Debug)]
struct FullDisk {
    inner: Cursor<Vec<u8>>,
    room: u64,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let pos = self.inner.position();
        if pos + buf.len() as u64 > self.room {
            return Err(std::io::Error::from_raw_os_error(28)); // ENOSPC
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn full_disk_is_a_clear_error_at_any_point() {
    let entries = sample_entries();
    let total = {
        let mut w = DbWriter::from_writer(Cursor::new(Vec::new()), "mem.imdb", "d").unwrap();
        for (e, px) in &entries {
            w.push(e.clone(), px).unwrap();
        }
        w.finish_into_inner().unwrap().1.file_len
    };
    for room in (0..total).step_by(101) {
        let sink = FullDisk {
            inner: Cursor::new(Vec::new()),
            room,
        };
        let result = DbWriter::from_writer(sink, "full.imdb", "d").and_then(|mut w| {
            for (e, px) in &entries {
                w.push(e.clone(), px)?;
            }
            w.finish_into_inner()
        });
        let msg = result
            .expect_err("write past the room succeeded")
            .to_string();
        assert!(
            msg.contains("full.imdb") && msg.contains("No space left"),
            "{msg}"
        );
    }
}

#[test]
fn failed_build_leaves_no_file_under_the_final_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.imdb");
    {
        let mut w = DbWriter::create(&path, "d").unwrap();
        let (e, px) = &sample_entries()[0];
        w.push(e.clone(), px).unwrap();
        // a wrong pixel count is refused ...
        assert!(w.push(e.clone(), &px[1..]).is_err());
        // ... and the writer is dropped without finish
    }
    assert!(!path.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn empty_database_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("e.imdb");
    DbWriter::create(&path, "").unwrap().finish().unwrap();
    let db = Database::open(&path).unwrap();
    assert!(db.is_empty());
    db.verify().unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn arbitrary_entries_round_trip(
        specs in prop::collection::vec(
            (0usize..4, 1u32..20, 1u32..20, any::<u32>(), ".{0,12}", prop::option::of(0u32..1000),
             prop::collection::vec((-500f32..500.0, -500f32..500.0), 0..5)),
            0..12)
    ) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.imdb");
        let mut w = DbWriter::create(&path, "prop").unwrap();
        let mut expect = Vec::new();
        for (k, wd, ht, seed, person, frame, lms) in specs {
            let kind = LayerKind::ALL[k];
            let mut e = Entry::new(kind, person.clone());
            e.width = wd;
            e.height = ht;
            e.source = frame.map(|f| SourceFrame { video: format!("{person}.mp4"), frame: f });
            e.group = frame.map(|f| format!("g{}", f % 3));
            e.group_index = frame;
            e.landmarks = lms.iter().map(|&(x, y)| Point::new(x, y)).collect();
            let px = pixels(kind, wd, ht, seed);
            w.push(e.clone(), &px).unwrap();
            expect.push((e, px));
        }
        w.finish().unwrap();
        let db = Database::open(&path).unwrap();
        prop_assert_eq!(db.len(), expect.len());
        for (i, (e, px)) in expect.iter().enumerate() {
            prop_assert_eq!(db.entry(i).unwrap(), e);
            prop_assert_eq!(db.pixels(i).unwrap(), &px[..]);
        }
    }
}
