//! The `innermouth db` commands through the real binary.

use assert_cmd::Command;

fn innermouth() -> Command {
    Command::cargo_bin("innermouth").unwrap()
}

#[test]
fn builtin_info_and_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("tongue.imdb");
    let out = innermouth()
        .args([
            "db",
            "tongue",
            "builtin",
            "--only",
            "D,A(te),B(ta)",
            "--brightness",
            "1.2",
            "--out",
        ])
        .arg(&db)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(stdout.contains("60 images, 1 groups"), "{stdout}");

    let out = innermouth()
        .args(["db", "info", "--verify"])
        .arg(&db)
        .assert()
        .success();
    let info = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    for needle in [
        "entries: 60",
        "kind tongue-rgba: 60",
        "builtin: 60",
        "syllable groups: 1",
        "image sizes: 241x201",
        "brightness 1.2",
        "all 60 images verified",
    ] {
        assert!(info.contains(needle), "{needle:?} not in {info}");
    }

    let sheet = dir.path().join("sheet.png");
    innermouth()
        .args([
            "db",
            "sheet",
            "--max",
            "12",
            "--columns",
            "6",
            "--scale",
            "0.25",
            "--out",
        ])
        .arg(&sheet)
        .arg(&db)
        .assert()
        .success();
    let img = image::open(&sheet).unwrap();
    // 6 columns of 60 px cells (241 * 0.25) plus 4 px gutters
    assert_eq!(img.width(), 6 * (60 + 4) + 4);
    assert_eq!(img.height(), 2 * (50 + 4) + 4);
}

#[test]
fn errors_are_reported_and_exit_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.imdb");
    std::fs::write(&junk, b"hello, not a database").unwrap();
    let out = innermouth()
        .args(["db", "info"])
        .arg(&junk)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("junk.imdb") && err.contains("not an innermouth database"),
        "{err}"
    );

    let out = innermouth()
        .args(["db", "tongue", "builtin", "--only", "A(te)", "--out"])
        .arg(dir.path().join("x.imdb"))
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("\"A(te)\" is not one of the 149"), "{err}");

    let ann = dir.path().join("groups.txt");
    std::fs::write(&ann, "D,B(ta) 0 10\n").unwrap();
    let out = innermouth()
        .args(["db", "tongue", "build", "video.mp4", "--groups"])
        .arg(&ann)
        .arg("--out")
        .arg(dir.path().join("t.imdb"))
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("148 of the 149 syllable groups are missing"),
        "{err}"
    );
    assert!(!dir.path().join("t.imdb").exists());
    // writing into the input is refused
    let out = innermouth()
        .args(["db", "sheet", "--out"])
        .arg(&junk)
        .arg(&junk)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("not one of the inputs"), "{err}");
}
