//! Following several faces through a video, each keeping its identity.
//!
//! Interviews, podcasts and dubbing reels show two or more people, and a
//! user names the one to process (`--face 1`) or asks for all of them; the
//! name must mean the same person in every frame. Each face is followed as
//! [`FaceTracker`](super::FaceTracker) follows one: from its own landmarks
//! frame to frame (a fit costs about a millisecond, a detection tens), with
//! the same periodic full-frame detections. Identity therefore comes first
//! from the face's own motion, not from matching detections afresh each
//! frame, so two faces that pass each other keep their names as long as
//! each fit stays on its face.
//!
//! Detections are matched to faces only where a detection is used anyway:
//! * a face due for its periodic detection takes the unused box that
//!   overlaps its last box most (intersection over union above 0.3), as the
//!   one-face tracker does; boxes are matched in order of overlap, so the
//!   order the detector lists them in never matters;
//! * a face whose fit is lost (it left the frame, or its scale jumped) is
//!   kept for [`IdentityConfig::keep_lost`] frames; while it is away a
//!   full-frame detection runs every [`IdentityConfig::search_every`]
//!   frames (every frame when no face is followed), and a box that belongs
//!   to no followed face and lies within [`IdentityConfig::return_gate`]
//!   face widths of where the lost face was last seen, at a similar size,
//!   gives it back its name;
//! * any other box is a new face. New faces are numbered on from the last
//!   name given, left to right among those found in the same frame, so the
//!   faces of the first frame are 0, 1, ... from left to right.
//!
//! With one face in the video this does exactly what
//! [`FaceTracker`](super::FaceTracker) does, frame for frame.

use super::track::{FitSource, Follow, TrackedFace, TrackerConfig};
use super::{FaceBox, LandmarkDetector, Landmarks};
use crate::raster::RgbImage;

/// A face's name for the whole video: 0, 1, ... in the order faces are
/// first seen (left to right among faces first seen in the same frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(transparent)]
pub struct FaceId(pub u32);

impl std::fmt::Display for FaceId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// How long lost faces are remembered and where they may come back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentityConfig {
    /// Frames a lost face keeps its name, to be given it back when it
    /// returns. Default: 250 (10 s at 25 fps).
    pub keep_lost: u32,
    /// While a face is lost and others are followed, a full-frame
    /// detection looks for it every this many frames. Default: 10 (0.4 s at
    /// 25 fps: a detection costs about a hundred fits).
    pub search_every: u32,
    /// How far from where it was last seen a returning face may reappear,
    /// in widths of its last box (centre to centre). Default: 1.5.
    pub return_gate: f64,
}

impl Default for IdentityConfig {
    fn default() -> Self {
        IdentityConfig {
            keep_lost: 250,
            search_every: 10,
            return_gate: 1.5,
        }
    }
}

/// One face of a frame with its name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifiedFace {
    /// The face's name for the whole video.
    pub id: FaceId,
    /// Its box, landmarks and where the box came from.
    pub tracked: TrackedFace,
}

impl IdentifiedFace {
    /// The 68 landmarks.
    #[must_use]
    pub fn landmarks(&self) -> &Landmarks {
        &self.tracked.face.landmarks
    }
}

#[derive(Debug)]
struct Track {
    id: FaceId,
    follow: Follow,
    /// The box of the last frame it was seen in.
    seen: FaceBox,
    /// Frames since it was lost (None: followed).
    lost_for: Option<u32>,
}

/// Follows every face from frame to frame, each with a stable [`FaceId`].
/// See the module docs.
#[derive(Debug)]
pub struct MultiFaceTracker<D: LandmarkDetector> {
    detector: D,
    config: TrackerConfig,
    identity: IdentityConfig,
    mean: Landmarks,
    tracks: Vec<Track>,
    next_id: u32,
    since_search: u32,
    current: Vec<IdentifiedFace>,
    most_faces: usize,
}

fn centre(b: &FaceBox) -> (f64, f64) {
    (
        (b.left + b.right) as f64 / 2.0,
        (b.top + b.bottom) as f64 / 2.0,
    )
}

/// Whether detection `d` is the face followed in box `f`.
fn same_face(d: &FaceBox, f: &FaceBox) -> bool {
    let (x, y) = centre(d);
    d.iou(f) > 0.3
        || (x >= f.left as f64 && x <= f.right as f64 && y >= f.top as f64 && y <= f.bottom as f64)
}

impl<D: LandmarkDetector> MultiFaceTracker<D> {
    /// A tracker over `detector` that remembers lost faces as
    /// [`IdentityConfig::default`] says.
    pub fn new(detector: D, config: TrackerConfig) -> Self {
        Self::with_identity(detector, config, IdentityConfig::default())
    }

    /// A tracker over `detector` remembering lost faces as `identity` says.
    pub fn with_identity(detector: D, config: TrackerConfig, identity: IdentityConfig) -> Self {
        let mean = detector.mean_shape();
        MultiFaceTracker {
            detector,
            config,
            identity,
            mean,
            tracks: Vec::new(),
            next_id: 0,
            since_search: 0,
            current: Vec::new(),
            most_faces: 0,
        }
    }

    /// The wrapped detector.
    pub fn detector_mut(&mut self) -> &mut D {
        &mut self.detector
    }

    /// The most faces that one full-frame detection has found so far.
    #[must_use]
    pub fn most_faces_seen(&self) -> usize {
        self.most_faces
    }

    /// How many faces have been named so far.
    #[must_use]
    pub fn faces_named(&self) -> u32 {
        self.next_id
    }

    /// Forgets every face (e.g. at a scene cut); names given stay given,
    /// so faces found afterwards get new ones.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.current.clear();
    }

    /// Forgets every face and every name given, for another video: its
    /// faces are named 0, 1, ... again.
    pub fn restart(&mut self) {
        self.reset();
        self.next_id = 0;
        self.most_faces = 0;
    }

    fn detect(&mut self, img: &RgbImage) -> Vec<FaceBox> {
        let boxes = self.detector.detect(img);
        self.most_faces = self.most_faces.max(boxes.len());
        boxes
    }

    fn take(&mut self, k: usize, img: &RgbImage, b: FaceBox) {
        let lm = self.detector.fit(img, &b);
        let t = &mut self.tracks[k];
        t.follow.calibrate(&self.mean, &b, &lm);
        t.follow.reset_smoothing();
        t.seen = b;
        t.lost_for = None;
        let tracked = t.follow.accept(b, lm, FitSource::Detected);
        self.current.push(IdentifiedFace { id: t.id, tracked });
    }

    /// The faces in this frame, in the order of their names (empty when
    /// there is none).
    pub fn next_frame(&mut self, img: &RgbImage) -> &[IdentifiedFace] {
        self.current.clear();
        let config = self.config.clone();
        let due = self
            .tracks
            .iter()
            .any(|t| t.lost_for.is_none() && t.follow.periodic_due(&config));
        let mut boxes = if due { Some(self.detect(img)) } else { None };
        let mut used = vec![false; boxes.as_ref().map_or(0, Vec::len)];
        // Faces due for the periodic detection take their boxes first, the
        // best-overlapping pair first.
        let mut detected = vec![None; self.tracks.len()];
        if let Some(bs) = &boxes {
            let mut pairs = Vec::new();
            for (k, t) in self.tracks.iter().enumerate() {
                if t.lost_for.is_some() || !t.follow.periodic_due(&config) {
                    continue;
                }
                let Some((_, prev)) = t.follow.last else {
                    continue;
                };
                for (j, b) in bs.iter().enumerate() {
                    let iou = prev.iou(b);
                    if iou > 0.3 {
                        pairs.push((iou, k, j));
                    }
                }
            }
            pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
            for (_, k, j) in pairs {
                if detected[k].is_none() && !used[j] {
                    detected[k] = Some(bs[j]);
                    used[j] = true;
                }
            }
        }
        let mut lost_now = false;
        for (k, box_detected) in detected.into_iter().enumerate() {
            if self.tracks[k].lost_for.is_some() {
                continue;
            }
            let fit = match box_detected {
                Some(b) => {
                    let lm = self.detector.fit(img, &b);
                    self.tracks[k].follow.calibrate(&self.mean, &b, &lm);
                    Some((b, lm, FitSource::Detected))
                }
                None => self.tracks[k]
                    .follow
                    .track(&mut self.detector, &self.mean, img)
                    .map(|(b, lm)| (b, lm, FitSource::Tracked)),
            };
            let t = &mut self.tracks[k];
            match fit {
                Some((b, lm, source)) => {
                    t.seen = b;
                    let tracked = t.follow.accept(b, lm, source);
                    self.current.push(IdentifiedFace { id: t.id, tracked });
                }
                None => {
                    t.follow.reset();
                    t.follow.since_detect = 0;
                    t.lost_for = Some(0);
                    lost_now = true;
                }
            }
        }
        let any_lost = self.tracks.iter().any(|t| t.lost_for.is_some());
        let searching = any_lost && self.since_search + 1 >= self.identity.search_every.max(1);
        if boxes.is_none() && (lost_now || self.current.is_empty() || searching) {
            boxes = Some(self.detect(img));
            used = vec![false; boxes.as_ref().map_or(0, Vec::len)];
        }
        match boxes {
            Some(bs) => {
                self.since_search = 0;
                self.assign(img, &bs, &used);
            }
            None => self.since_search += 1,
        }
        let keep = self.identity.keep_lost;
        self.tracks.retain_mut(|t| match &mut t.lost_for {
            Some(n) => {
                *n += 1;
                *n <= keep
            }
            None => true,
        });
        self.current.sort_by_key(|f| f.id);
        &self.current
    }

    /// Gives the boxes that belong to no followed face back to lost faces
    /// within the gate (nearest first), and names the rest as new faces.
    fn assign(&mut self, img: &RgbImage, boxes: &[FaceBox], used: &[bool]) {
        let followed: Vec<FaceBox> = self
            .current
            .iter()
            .map(|f| f.tracked.face.face_box)
            .collect();
        let free: Vec<usize> = (0..boxes.len())
            .filter(|&j| !used[j] && !followed.iter().any(|f| same_face(&boxes[j], f)))
            .collect();
        let mut pairs = Vec::new();
        for (k, t) in self.tracks.iter().enumerate() {
            if t.lost_for.is_none() {
                continue;
            }
            let (sx, sy) = centre(&t.seen);
            let side = t.seen.width().max(1) as f64;
            for &j in &free {
                let (bx, by) = centre(&boxes[j]);
                let d = (bx - sx).hypot(by - sy) / side;
                let scale = boxes[j].width() as f64 / side;
                if d <= self.identity.return_gate && (0.67..=1.5).contains(&scale) {
                    pairs.push((d, k, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut taken = vec![false; boxes.len()];
        let mut given = vec![false; self.tracks.len()];
        for (_, k, j) in pairs {
            if !given[k] && !taken[j] {
                given[k] = true;
                taken[j] = true;
                self.take(k, img, boxes[j]);
            }
        }
        let mut new: Vec<FaceBox> = free
            .into_iter()
            .filter(|&j| !taken[j])
            .map(|j| boxes[j])
            .collect();
        new.sort_by_key(|b| (b.left, b.top));
        for b in new {
            let id = FaceId(self.next_id);
            self.next_id += 1;
            self.tracks.push(Track {
                id,
                follow: Follow::new(&self.config),
                seen: b,
                lost_for: None,
            });
            let k = self.tracks.len() - 1;
            self.take(k, img, b);
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::face::{FaceChoice, FaceSelector, FaceTracker, LANDMARK_COUNT};
    use crate::raster::Point;

    /// A face of the scene: its box's left, top and side (px).
    pub(crate) type Person = (f32, f32, f32);

    /// A stand-in detector over a scripted scene: it finds every person at
    /// least 70 % inside the frame (listing them in a shuffled order), and a
    /// fit snaps to the person its box overlaps most, as dlib's fit snaps
    /// to the face under the box.
    pub(crate) struct Scene {
        pub people: Vec<Option<Person>>,
        pub frame: u32,
        pub detections: u32,
        size: (f32, f32),
    }

    impl Scene {
        pub(crate) fn new(size: (u32, u32)) -> Self {
            Scene {
                people: Vec::new(),
                frame: 0,
                detections: 0,
                size: (size.0 as f32, size.1 as f32),
            }
        }
    }

    fn mean() -> Landmarks {
        let mut p = [Point::default(); LANDMARK_COUNT];
        for (i, q) in p.iter_mut().enumerate() {
            let a = ((i * 37) % 68) as f32 / 68.0;
            let b = ((i * 23 + 11) % 68) as f32 / 68.0;
            *q = Point::new(0.1 + 0.8 * a, 0.1 + 0.8 * b);
        }
        Landmarks(p)
    }

    pub(crate) fn landmarks_of(p: Person) -> Landmarks {
        let mut m = mean();
        for q in &mut m.0 {
            *q = Point::new(p.0 + p.2 * q.x, p.1 + p.2 * q.y);
        }
        m
    }

    fn box_of(p: Person) -> FaceBox {
        let (l, t) = (p.0.round() as i64, p.1.round() as i64);
        let s = p.2.round() as i64;
        FaceBox {
            left: l,
            top: t,
            right: l + s - 1,
            bottom: t + s - 1,
        }
    }

    impl LandmarkDetector for Scene {
        fn detect(&mut self, _: &RgbImage) -> Vec<FaceBox> {
            self.detections += 1;
            let (w, h) = self.size;
            let mut boxes: Vec<FaceBox> = self
                .people
                .iter()
                .flatten()
                .filter(|p| {
                    let ix = ((p.0 + p.2).min(w) - p.0.max(0.0)).max(0.0);
                    let iy = ((p.1 + p.2).min(h) - p.1.max(0.0)).max(0.0);
                    ix * iy >= 0.7 * p.2 * p.2
                })
                .map(|p| box_of(*p))
                .collect();
            if self.frame % 2 == 1 {
                boxes.reverse();
            }
            boxes
        }

        fn fit(&mut self, _: &RgbImage, b: &FaceBox) -> Landmarks {
            let best = self
                .people
                .iter()
                .flatten()
                .map(|p| (box_of(*p).iou(b), *p))
                .filter(|(iou, _)| *iou > 0.2)
                .max_by(|a, b| a.0.total_cmp(&b.0));
            match best {
                Some((_, p)) => landmarks_of(p),
                // Nothing under the box: the mean shape in it.
                None => landmarks_of((b.left as f32, b.top as f32, b.width() as f32)),
            }
        }

        fn mean_shape(&self) -> Landmarks {
            mean()
        }
    }

    const SIZE: (u32, u32) = (720, 400);

    fn tracker(redetect_every: u32) -> MultiFaceTracker<Scene> {
        let config = TrackerConfig {
            redetect_every,
            ..TrackerConfig::default()
        };
        MultiFaceTracker::new(Scene::new(SIZE), config)
    }

    /// Where the tracker's face `id` is: its landmarks' first point.
    fn at(faces: &[IdentifiedFace], id: u32) -> Option<Point> {
        faces
            .iter()
            .find(|f| f.id == FaceId(id))
            .map(|f| f.landmarks().get(0))
    }

    fn close(a: Option<Point>, p: Person) -> bool {
        a.is_some_and(|a| a.distance(landmarks_of(p).get(0)) < 1.0)
    }

    #[test]
    fn faces_are_named_left_to_right_and_keep_their_names_when_they_cross() {
        let img = RgbImage::new(SIZE.0, SIZE.1);
        // A walks right, B walks left a little lower; they pass each other
        // around frame 37, their boxes overlapping; detections every 4
        // frames list the boxes in a changing order.
        let mut t = tracker(4);
        let (mut swapped_sides, mut selected_left) = (false, 0);
        let mut left = FaceSelector::new(FaceChoice::Left);
        for f in 0..75 {
            let a = (40.0 + 8.0 * f as f32, 100.0, 120.0);
            let b = (560.0 - 8.0 * f as f32, 150.0, 120.0);
            let scene = t.detector_mut();
            scene.frame = f;
            scene.people = vec![Some(b), Some(a)];
            let faces = t.next_frame(&img).to_vec();
            assert_eq!(faces.len(), 2, "frame {f}: {faces:?}");
            assert!(close(at(&faces, 0), a), "frame {f}: face 0 is A");
            assert!(close(at(&faces, 1), b), "frame {f}: face 1 is B");
            swapped_sides |= a.0 > b.0 + 120.0;
            let chosen = left.select(&faces);
            if chosen.len() == 1 && close(Some(chosen[0].landmarks().get(0)), a) {
                selected_left += 1;
            }
        }
        assert!(swapped_sides, "the faces passed each other");
        assert_eq!(selected_left, 75, "`left` stays A after the crossing");
        assert_eq!(t.faces_named(), 2);
    }

    #[test]
    fn a_face_that_leaves_for_a_while_gets_its_name_back() {
        let img = RgbImage::new(SIZE.0, SIZE.1);
        let mut t = tracker(100);
        let a = (60.0, 120.0, 120.0);
        let mut away = 0;
        for f in 0..160u32 {
            // B sits at 480, walks out to the right from frame 20, is away
            // for frames 40-99, and walks back in to 480 by frame 119.
            let b = match f {
                0..=19 => Some(480.0),
                20..=39 => Some(480.0 + 14.0 * (f - 19) as f32),
                40..=99 => None,
                100..=119 => Some(760.0 - 14.0 * (f - 99) as f32),
                _ => Some(480.0),
            }
            .map(|x| (x, 160.0, 120.0));
            let scene = t.detector_mut();
            scene.frame = f;
            scene.people = vec![Some(a), b];
            let faces = t.next_frame(&img).to_vec();
            assert!(close(at(&faces, 0), a), "frame {f}: A keeps name 0");
            if !(30..125).contains(&f) {
                assert!(close(at(&faces, 1), b.unwrap()), "frame {f}: B is face 1");
            }
            if b.is_none() {
                assert_eq!(faces.len(), 1, "frame {f}: only A while B is away");
                away += 1;
            }
        }
        assert_eq!(away, 60);
        assert_eq!(t.faces_named(), 2, "no third name for the returning face");
        // Searching while B was away cost a detection every 10 frames, not
        // one per frame.
        assert!(
            t.detector_mut().detections < 20,
            "{} detections",
            t.detector_mut().detections
        );
    }

    #[test]
    fn a_face_away_longer_than_it_is_kept_gets_a_new_name() {
        let img = RgbImage::new(SIZE.0, SIZE.1);
        let identity = IdentityConfig {
            keep_lost: 20,
            ..IdentityConfig::default()
        };
        let config = TrackerConfig {
            redetect_every: 25,
            ..TrackerConfig::default()
        };
        let mut t = MultiFaceTracker::with_identity(Scene::new(SIZE), config, identity);
        let (a, b) = ((60.0, 120.0, 120.0), (480.0, 160.0, 120.0));
        for f in 0..110u32 {
            // B walks out to the right over frames 10-29 and is away until
            // frame 79 (40 frames lost > 20 kept), then is back at once.
            let bx = match f {
                0..=9 => Some(480.0),
                10..=29 => Some(480.0 + 14.0 * (f - 9) as f32),
                30..=79 => None,
                _ => Some(480.0),
            };
            let scene = t.detector_mut();
            scene.frame = f;
            scene.people = vec![Some(a), bx.map(|x| (x, b.1, b.2))];
            let faces = t.next_frame(&img).to_vec();
            // A face that is not lost is found at the next periodic
            // detection (frame 100).
            if f >= 100 {
                let ids: Vec<_> = faces
                    .iter()
                    .map(|f| (f.id, f.tracked.face.face_box.left))
                    .collect();
                assert!(close(at(&faces, 2), b), "frame {f}: {ids:?}");
            }
        }
        assert_eq!(t.faces_named(), 3);
    }

    #[test]
    fn with_one_face_it_tracks_as_the_one_face_tracker_does() {
        let img = RgbImage::new(SIZE.0, SIZE.1);
        let config = TrackerConfig {
            redetect_every: 7,
            ..TrackerConfig::default()
        };
        let mut one = FaceTracker::new(Scene::new(SIZE), config.clone());
        let mut many = MultiFaceTracker::new(Scene::new(SIZE), config);
        for f in 0..120u32 {
            // Drifts, grows, leaves to the right and comes back elsewhere.
            let p = match f {
                0..=39 => (
                    100.0 + 3.0 * f as f32,
                    90.0 + f as f32 * 0.5,
                    120.0 + 0.5 * f as f32,
                ),
                40..=59 => (220.0 + 30.0 * (f - 39) as f32, 110.0, 140.0),
                _ => (150.0, 150.0, 130.0),
            };
            one.detector_mut().people = vec![Some(p)];
            many.detector_mut().people = vec![Some(p)];
            let a = one.next_frame(&img);
            let b = many.next_frame(&img).first().map(|f| f.tracked);
            assert_eq!(a, b, "frame {f}");
        }
        assert_eq!(
            one.detector_mut().detections,
            many.detector_mut().detections
        );
    }

    #[test]
    fn the_choice_names_the_faces_processed() {
        let img = RgbImage::new(SIZE.0, SIZE.1);
        let mut t = tracker(100);
        // The right face is the larger.
        let (a, b) = ((60.0, 120.0, 110.0), (480.0, 100.0, 150.0));
        t.detector_mut().people = vec![Some(b), Some(a)];
        let faces = t.next_frame(&img).to_vec();
        let pick = |c: &str| {
            FaceSelector::new(FaceChoice::parse(c).unwrap())
                .select(&faces)
                .iter()
                .map(|f| f.id.0)
                .collect::<Vec<_>>()
        };
        assert_eq!(pick("largest"), [1]);
        assert_eq!(pick("left"), [0]);
        assert_eq!(pick("right"), [1]);
        assert_eq!(pick("0"), [0]);
        assert_eq!(pick("7"), Vec::<u32>::new());
        assert_eq!(pick("all"), [0, 1]);
        let err = FaceChoice::parse("biggest").unwrap_err().to_string();
        assert!(
            err.contains("biggest") && err.contains("largest, left, right, all"),
            "{err}"
        );
        // `largest` keeps its face while it is there, and takes the largest
        // there is when it is gone.
        let mut largest = FaceSelector::new(FaceChoice::Largest);
        assert_eq!(largest.select(&faces)[0].id, FaceId(1));
        let without = [faces[0]];
        assert_eq!(largest.select(&without)[0].id, FaceId(0));
        assert_eq!(largest.select(&faces)[0].id, FaceId(0));
    }
}
