//! Every timing format on a hand-written fixture and on the real files of
//! ../shared/data: the normalised timeline and the tongue plan, as insta
//! snapshots.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use innermouth::phonetics::{Catalogue, NOMINAL_GROUP_IMAGES};
use innermouth::timing::{self, Format, LoadOptions, Timeline};
use innermouth::tongue::TonguePlan;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from("tests/fixtures/timing").join(name)
}

/// The timeline and the plan as text, with the shared folder's absolute
/// path replaced so snapshots do not depend on the checkout.
fn report(t: &Timeline, frames: u32) -> String {
    let mut s = String::new();
    writeln!(s, "format: {}  fps: {}", t.format.name(), t.fps).unwrap();
    for y in &t.syllables {
        writeln!(
            s,
            "  {:>5}..{:<5} {:<14} {} {}",
            y.start_frame,
            y.end_frame,
            y.label,
            y.syllable.class(),
            y.syllable.pattern()
        )
        .unwrap();
    }
    let plan = TonguePlan::new(t, frames, &Catalogue::full(NOMINAL_GROUP_IMAGES)).unwrap();
    write!(s, "{plan}").unwrap();
    let shared = common::shared_dir().display().to_string();
    s.replace(&shared, "<shared>")
}

fn load(path: &Path, fps: f64) -> Timeline {
    timing::load(path, Format::Auto, fps).unwrap()
}

#[test]
fn sentence_text_of_the_paper() {
    let t = load(&fixture("i_take_a_yellow_book_and.txt"), 30.0);
    assert_eq!(t.format, Format::Sentence);
    insta::assert_snapshot!(report(&t, 75));
}

#[test]
fn textgrid_long_form() {
    let t = load(&fixture("take_the_yellow_book.long.TextGrid"), 30.0);
    assert_eq!(t.format, Format::TextGrid);
    // MFA's words tier keeps "take" and "the" apart: T EY K | DH AH.
    let labels: Vec<_> = t.syllables.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["T EY K", "DH AH", "Y EH", "L OW", "B UH K"]);
    insta::assert_snapshot!(report(&t, 60));
}

#[test]
fn textgrid_short_form() {
    let t = load(&fixture("three_red_ships.short.TextGrid"), 30.0);
    assert_eq!(t.format, Format::TextGrid);
    insta::assert_snapshot!(report(&t, 60));
}

#[test]
fn rhubarb_tsv_json_and_dat_agree() {
    let tsv = load(&fixture("hello_yellow.rhubarb.tsv"), 30.0);
    let json = load(&fixture("hello_yellow.rhubarb.json"), 30.0);
    let mut o = LoadOptions::new(30.0);
    o.dat_fps = Some(24.0);
    let dat = timing::load_with(fixture("hello_yellow.rhubarb.dat"), Format::Auto, &o).unwrap();
    assert_eq!(
        (tsv.format, json.format, dat.format),
        (Format::RhubarbTsv, Format::RhubarbJson, Format::MohoDat)
    );
    assert_eq!(tsv.syllables, json.syllables);
    // The .dat is quantised to 24 fps: same syllables, frames within one.
    assert_eq!(tsv.syllables.len(), dat.syllables.len());
    for (a, b) in tsv.syllables.iter().zip(&dat.syllables) {
        assert_eq!(a.label, b.label);
        assert!(a.start_frame.abs_diff(b.start_frame) <= 1, "{a:?} {b:?}");
    }
    insta::assert_snapshot!("rhubarb_tsv", report(&tsv, 60));
    insta::assert_snapshot!("moho_dat_24fps", report(&dat, 60));
}

#[test]
fn papagayo_pgo() {
    let t = load(&fixture("the_yellow_book.pgo"), 30.0);
    assert_eq!(t.format, Format::Papagayo);
    insta::assert_snapshot!(report(&t, 60));
}

#[test]
fn styletalk_phoneme_ids_real() {
    let Some(table) = common::shared("data/talking/sty_phindex.json") else {
        return;
    };
    // Frame counts of the matching videos (ffprobe -count_frames).
    for (name, frames) in [("li", 302), ("ng", 752), ("noem", 542), ("reagan", 782)] {
        let Some(p) = common::shared(&format!("data/talking/sty_{name}.phonemes.json")) else {
            return;
        };
        let mut o = LoadOptions::new(30.0);
        o.id_table = Some(table.clone());
        let t = timing::load_with(&p, Format::Auto, &o).unwrap();
        assert_eq!(t.format, Format::PhonemeIds);
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
        // Every non-silent frame of the list is inside some syllable.
        let ids: Vec<i64> = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        for (f, id) in ids.iter().enumerate() {
            let f = f as u32;
            let covered = t
                .syllables
                .iter()
                .any(|s| s.start_frame <= f && f < s.end_frame);
            assert_eq!(
                covered,
                *id != 31 && *id != 24,
                "sty_{name} frame {f} id {id}"
            );
        }
        insta::assert_snapshot!(format!("styletalk_{name}"), report(&t, frames));
    }
}

#[test]
fn grid_align_real() {
    let Some(p) = common::shared("data/talking/grid_s2_swwp2s.align") else {
        return;
    };
    let t = load(&p, 25.0);
    assert_eq!(t.format, Format::GridAlign);
    let labels: Vec<_> = t.syllables.iter().map(|s| s.label.as_str()).collect();
    // "set white with p two soon"
    assert_eq!(
        labels,
        ["S EH T", "W AY T", "W IH DH", "P IY", "T UW", "S UW N"]
    );
    insta::assert_snapshot!(report(&t, 75));
}

#[test]
fn timed_words_and_transcript() {
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("words.txt");
    std::fs::write(&w, "0.10 0.40 take\n0.40 0.50 the\n0.50 0.90 yellow\n").unwrap();
    let t = timing::load(&w, Format::Auto, 30.0).unwrap();
    assert_eq!(t.format, Format::Words);
    let labels: Vec<_> = t.syllables.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["T EY K", "DH AH", "Y EH", "L OW"]);
    let tr = dir.path().join("transcript.txt");
    std::fs::write(&tr, "take the yellow book\n").unwrap();
    assert!(
        timing::load(&tr, Format::Auto, 30.0).is_err(),
        "needs the frame count"
    );
    let mut o = LoadOptions::new(30.0);
    o.frames = Some(60);
    let t = timing::load_with(&tr, Format::Auto, &o).unwrap();
    assert_eq!(t.format, Format::Transcript);
    assert_eq!(t.syllables.len(), 5);
    assert!(t.warnings.iter().any(|w| w.contains("spread evenly")));
}

#[test]
fn bad_inputs_are_errors_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, usize)] = &[
        ("a.txt", "ai:0\nte:5\nik:3\n", 3),
        ("b.txt", "ai:0\nzz%:5\n", 2),
        ("c.tsv", "0.0\tX\n0.1\tQ\n", 2),
        ("d.dat", "MohoSwitch1\n1 X\nx A\n", 3),
        ("e.pgo", "lipsync version 1\na.wav\n24\nmany\n", 4),
        ("f.TextGrid", "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"phones\"\n0\n1\n1\n0\n1\n", 13),
        ("g.align", "0 100 sil\n50 20 set\n", 2),
    ];
    for (name, text, line) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let e = timing::load(&p, Format::Auto, 30.0).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&format!("{name}:{line}:")), "{name}: {msg}");
        assert!(msg.contains("expected"), "{name}: {msg}");
    }
}

#[test]
fn phoneme_id_table_is_found_beside_the_list_or_built_in() {
    let dir = tempfile::tempdir().unwrap();
    let list = dir.path().join("clip_seq.json");
    // A table that numbers differently from StyleTalk's: 0 = SIL, 1 = T, 2 = EH.
    std::fs::write(&list, "[0, 1, 1, 2, 2, 2, 0]").unwrap();
    let t = timing::load(&list, Format::Auto, 30.0).unwrap();
    assert!(
        t.warnings.iter().any(|w| w.contains("built-in")),
        "{:?}",
        t.warnings
    );
    // Read with StyleTalk's ids (0 = AA, 1 = AE, 2 = AH): four vowels.
    let labels: Vec<_> = t.syllables.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["AA", "AE", "AH", "AA"]);
    std::fs::write(
        dir.path().join("my_phindex.json"),
        r#"{"SIL": 0, "T": 1, "EH": 2}"#,
    )
    .unwrap();
    let t = timing::load(&list, Format::Auto, 30.0).unwrap();
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    assert_eq!(t.syllables[0].label, "T EH");
    assert_eq!(
        (t.syllables[0].start_frame, t.syllables[0].end_frame),
        (1, 6)
    );
}
