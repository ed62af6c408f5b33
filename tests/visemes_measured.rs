//! The viseme table of `innermouth animate` against the openings real
//! speakers show: the StyleTalk clips of `shared/data/talking` with their
//! per-frame phonemes (`animate::measure`).

mod common;

use innermouth::animate::measure::{
    frame_phonemes, measure_clip, PhonemeClass, PhonemeOpenings, MIN_RUNS,
};
use innermouth::animate::{viseme_for, CHIN_SHARE, LOWER_LIP_SHARE};
use innermouth::face::DlibLandmarks;

const CLIPS: [&str; 4] = ["sty_li", "sty_noem", "sty_ng", "sty_reagan"];

/// The opening may differ from the measured median by two standard errors
/// of that median (the measurement's own uncertainty, from its quartiles
/// and run count), and never less than this, in inter-eye distances: 0.01
/// is 0.6-0.7 px at the clips' inter-eye distance, below what dlib's
/// landmarks resolve.
const MIN_OPEN_TOLERANCE: f32 = 0.01;
/// The width ratio may differ by this: the per-phoneme medians range over
/// 0.93-1.07, their quartiles spread about 0.05.
const WIDTH_TOLERANCE: f32 = 0.03;
/// The jaw's shares may differ by this from each clip's median: they range
/// 0.44-0.84 (lower lip) and 0.01-0.92 (chin) over the four clips.
const SHARE_TOLERANCE: f32 = 0.1;

#[test]
fn viseme_table_agrees_with_the_measured_openings() {
    let mut clips = Vec::new();
    for name in CLIPS {
        let Some(video) = common::shared(&format!("data/talking/{name}.mp4")) else {
            return;
        };
        let Some(list) = common::shared(&format!("data/talking/{name}.phonemes.json")) else {
            return;
        };
        let labels = frame_phonemes(&list, None).unwrap();
        let (shift, samples) =
            measure_clip(&video, &labels, DlibLandmarks::new(None).unwrap()).unwrap();
        println!(
            "{name}: {} runs, labels shifted {shift:+} frames",
            samples.len()
        );
        assert!(shift.abs() <= 4, "{name}: shift {shift}");
        clips.push(samples);
    }
    let table = PhonemeOpenings::of_clips(&clips);
    println!("{}", table.markdown());
    let class = |c: PhonemeClass| table.classes.iter().find(|(k, _)| *k == c).unwrap().1;
    // What any speaker does: lips together for /p b m/, apart for vowels.
    let bilabial = class(PhonemeClass::Bilabial).opening;
    let open = class(PhonemeClass::OpenVowel).opening;
    assert!(bilabial < 0.05, "bilabials open {bilabial:.3}");
    assert!(
        open > 3.0 * bilabial,
        "open vowels {open:.3} vs bilabials {bilabial:.3}"
    );
    let mut failures = Vec::new();
    for (p, st) in &table.phonemes {
        let st = if st.runs >= MIN_RUNS || *p == innermouth::phonetics::Phoneme::Y {
            *st
        } else {
            class(PhonemeClass::of(*p))
        };
        let v = viseme_for(p.arpabet()).unwrap();
        let tol = MIN_OPEN_TOLERANCE.max(2.0 * st.median_error());
        if (v.open - st.opening).abs() > tol {
            failures.push(format!(
                "{}: open {:.3}, measured {:.3} +- {tol:.3}",
                p.arpabet(),
                v.open,
                st.opening
            ));
        }
        if (v.width - st.width_ratio).abs() > WIDTH_TOLERANCE {
            failures.push(format!(
                "{}: width {:.3}, measured {:.3}",
                p.arpabet(),
                v.width,
                st.width_ratio
            ));
        }
    }
    let jaw = table.jaw.unwrap();
    if (jaw.lower_lip - LOWER_LIP_SHARE).abs() > SHARE_TOLERANCE {
        failures.push(format!(
            "lower-lip share {LOWER_LIP_SHARE}, measured {:.2}",
            jaw.lower_lip
        ));
    }
    if (jaw.chin - CHIN_SHARE).abs() > SHARE_TOLERANCE {
        failures.push(format!("chin share {CHIN_SHARE}, measured {:.2}", jaw.chin));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
