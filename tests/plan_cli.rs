//! `innermouth plan` through the real binary: the paper's example, the JSON
//! schema, real files, and clear errors.

mod common;

use assert_cmd::Command;

fn plan() -> Command {
    Command::cargo_bin("innermouth").unwrap()
}

#[test]
fn the_papers_example_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.json");
    plan()
        .args([
            "plan",
            "--timing",
            "examples/timing/i_take_a_yellow_book_and.txt",
        ])
        .args([
            "--fps",
            "30",
            "--frames",
            "75",
            "--db-images",
            "12",
            "--json",
        ])
        .arg(&out)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let groups = v["groups"].as_array().unwrap();
    let got: Vec<(Vec<String>, Vec<String>, String)> = groups
        .iter()
        .map(|g| {
            let strs = |k: &str| {
                g[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|s| s.as_str().unwrap().to_string())
                    .collect::<Vec<_>>()
            };
            (
                strs("syllables"),
                strs("classes"),
                g["entry"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want = |s: [&str; 3], c: [&str; 3], e: &str| {
        (
            s.map(String::from).to_vec(),
            c.map(String::from).to_vec(),
            e.to_string(),
        )
    };
    assert_eq!(
        got,
        [
            want(["ai", "te", "ik"], ["D", "A", "D"], "D,A(te),D"),
            want(["a", "je", "lou"], ["D", "A", "B"], "D,A(je),B(ta)"),
            want(["buk", "e", "nd"], ["D", "A", "D"], "D,A(e),D"),
        ]
    );
    // Eq. 2 for the first group: I_N = 20 frames (4..24), D_N = 12.
    let imgs: Vec<u64> = groups[0]["db_images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    let want: Vec<u64> = (1..=20u64).map(|n| (n * 12).div_ceil(20) - 1).collect();
    assert_eq!(imgs, want);
    assert_eq!(v["fps"], 30.0);
    assert_eq!(v["frames"], 75);
    assert!(v["substitutions"].as_array().unwrap().is_empty());
    assert!(v["warnings"].as_array().unwrap().is_empty());
    insta::assert_snapshot!(text);
}

#[test]
fn real_styletalk_and_grid_files() {
    let (Some(sty), Some(table), Some(grid)) = (
        common::shared("data/talking/sty_noem.phonemes.json"),
        common::shared("data/talking/sty_phindex.json"),
        common::shared("data/talking/grid_s2_swwp2s.align"),
    ) else {
        return;
    };
    let out = plan()
        .args([
            "plan",
            "--format",
            "phoneme-ids",
            "--fps",
            "30",
            "--frames",
            "542",
            "--timing",
        ])
        .arg(&sty)
        .arg("--id-table")
        .arg(&table)
        .assert()
        .success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("read as phoneme-ids"), "{stdout}");
    assert!(stdout.contains(" -> D,"), "{stdout}");
    let out = plan()
        .args(["plan", "--fps", "25", "--frames", "75", "--timing"])
        .arg(&grid)
        .assert()
        .success();
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(
        stdout.contains("[S EH T, W AY T] [A, D] -> D,A(te),D"),
        "{stdout}"
    );
}

#[test]
fn errors_are_clear_and_exit_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "ai:0\nte:x\n").unwrap();
    let out = plan()
        .args(["plan", "--fps", "30", "--frames", "75", "--timing"])
        .arg(&bad)
        .assert()
        .failure();
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(
        err.contains("bad.txt:2:") && err.contains("expected"),
        "{err}"
    );
    // Frames outside the video.
    let out = plan()
        .args(["plan", "--fps", "30", "--frames", "40", "--timing"])
        .arg("examples/timing/i_take_a_yellow_book_and.txt")
        .assert()
        .failure();
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(err.contains("outside the video"), "{err}");
    // Unknown format name, on a file that parses in its own format.
    let out = plan()
        .args([
            "plan", "--fps", "30", "--frames", "400", "--format", "nope", "--timing",
        ])
        .arg("examples/timing/i_take_a_yellow_book_and.txt")
        .assert()
        .failure();
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(err.contains("nope") && err.contains("textgrid"), "{err}");
    // The JSON output may not overwrite the (valid) input.
    let good = dir.path().join("good.txt");
    std::fs::write(&good, "ai:0\nte:6\nik:12\n").unwrap();
    let out = plan()
        .args(["plan", "--fps", "30", "--frames", "75", "--timing"])
        .arg(&good)
        .arg("--json")
        .arg(&good)
        .assert()
        .failure();
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(err.contains("output path"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&good).unwrap(),
        "ai:0\nte:6\nik:12\n"
    );
}
