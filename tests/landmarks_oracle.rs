//! Golden test: our face boxes and 68 landmarks against dlib C++'s on the
//! reference frames of `shared/oracle/landmarks/`.

mod common;

use innermouth::face::{DlibLandmarks, FaceBox, LandmarkDetector};
use innermouth::raster::read_rgb;

struct RefFace {
    face_box: FaceBox,
    points: Vec<[f64; 2]>,
}

fn reference() -> Option<Vec<(std::path::PathBuf, Vec<RefFace>)>> {
    let jsonl = common::shared("oracle/landmarks/dlib_cpp_reference.jsonl")?;
    let dir = jsonl.parent().unwrap().to_path_buf();
    let teeth = common::shared_dir().join("data/teeth");
    let text = std::fs::read_to_string(&jsonl).unwrap();
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let name = v["image"].as_str().unwrap();
        let path = if dir.join(name).exists() {
            dir.join(name)
        } else {
            teeth.join(name)
        };
        let faces = v["faces"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let b: Vec<i64> = f["box_ltrb_inclusive"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_i64().unwrap())
                    .collect();
                RefFace {
                    face_box: FaceBox {
                        left: b[0],
                        top: b[1],
                        right: b[2],
                        bottom: b[3],
                    },
                    points: f["landmarks68"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                        .collect(),
                }
            })
            .collect();
        out.push((path, faces));
    }
    Some(out)
}

#[test]
fn boxes_and_landmarks_equal_dlib_cpp() {
    let Some(refs) = reference() else { return };
    let Some(_) = common::shared("data/teeth") else {
        return;
    };
    let mut dlib = DlibLandmarks::new(None).expect("landmark model (apt-get install libdlib-data)");
    assert!(refs.len() >= 10, "reference set has {} images", refs.len());
    let mut faces_checked = 0;
    for (path, faces) in &refs {
        let img = read_rgb(path).unwrap();
        let ours = dlib.detect(&img);
        for rf in faces {
            let best = ours.iter().map(|b| b.iou(&rf.face_box)).fold(0.0, f64::max);
            assert!(
                best >= 0.8,
                "{}: dlib box {:?}, ours {:?} (best IoU {best:.3})",
                path.display(),
                rf.face_box,
                ours
            );
            let lm = dlib.fit(&img, &rf.face_box);
            for (i, (p, q)) in lm.0.iter().zip(&rf.points).enumerate() {
                let d = ((p.x as f64 - q[0]).powi(2) + (p.y as f64 - q[1]).powi(2)).sqrt();
                assert!(
                    d <= 0.5,
                    "{}: landmark {i} at ({}, {}), dlib C++ ({}, {})",
                    path.display(),
                    p.x,
                    p.y,
                    q[0],
                    q[1]
                );
            }
            faces_checked += 1;
        }
    }
    eprintln!("checked {faces_checked} reference faces");
    assert!(faces_checked >= 10);
}
