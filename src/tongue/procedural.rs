//! The built-in tongue database: a parametric tongue animated through the
//! Table 3 patterns for all 149 syllable groups (METHOD 3.1).
//!
//! For users without a tongue capture, the project renders its own tongue
//! database. The tongue is seen from the front, as through a mouth held open,
//! in the 241x201 crop of the other databases. Its shape moves through the
//! poses of Table 3, so it is a parametric surface, but what it looks like
//! is measured on photos of real tongues ([`crate::tongue::learn`]):
//!
//! * **body**: a dome whose cross-section is elliptical, spanning the mouth
//!   width and running down out of the crop (towards the lower teeth);
//! * **blade and tip**: the top of the silhouette, a real tongue's outline
//!   from its tip (a long, rounded taper), whose height ([`Pose::tip_y`]),
//!   width and taper length move per pose;
//! * **underside**: when the tip is raised (/t/) or curled back (/r/) the
//!   camera sees the smooth, redder underside with the frenulum and the two
//!   lingual veins ([`Pose::underside`] blends the two materials).
//!
//! The surface's colour is the photos' layout (redder tip and margins, a
//! paler coated middle) and their texture, synthesised from the figures
//! measured on them with the filters that measured them (pale specks on a
//! red ground, three bands of size). Shading is computed from the surface's
//! height field: a diffuse term, a faint Blinn-Phong highlight broken up by
//! noise (the moist look), a median groove (a shallow valley along the
//! middle of the dorsum) and occlusion darkening at the margins and for
//! poses deep in the mouth. All noise is a deterministic hash of
//! coordinates in the tongue's own frame, so the texture moves with the
//! tongue and the database is reproducible.
//!
//! **Animation.** Each of the 14 Table 3 patterns is a short list of key
//! poses (consonant pose, then vowel pose): /th/ puts the tip against the
//! upper teeth, /t/ at the alveolar ridge (underside partly visible), /r/
//! curls it back (underside fully visible), /j/ raises the front of the
//! dorsum, /e/ shows the dorsum in the middle of the mouth, and hidden states
//! keep the tongue low (behind the lower teeth), /k/ with the body bunched
//! back. A syllable group is the concatenation of its patterns' key poses,
//! framed by the hidden pose at both ends, over [`FRAMES_PER_GROUP`] frames
//! (about 2 s at 30 fps, METHOD 3.1): each pattern's poses within its own
//! share of the frames, as the tongue plan plays a group slot by slot
//! ([`Group::poses`]), each key held briefly and joined by smoothstep
//! transitions.
//!
//! Syllable classes and patterns are a local enum here ([`Pattern`]); group
//! names use the spelling `D,A(te),B(ta)` (classes joined by commas, a
//! pattern in parentheses after A, B and C).

use std::path::Path;

use crate::db::{DbSummary, DbWriter, Entry, LayerKind, CROP_HEIGHT, CROP_WIDTH};
use crate::error::{Error, Result};
use crate::raster::{Rgba, RgbaImage};
use crate::tongue::learn::{LEARNED, OUTLINE_REACH};

/// Frames of one rendered syllable group: about 2 s (METHOD 3.1) at 30 fps.
pub const FRAMES_PER_GROUP: usize = 60;
/// Frame rate the built-in database is rendered for.
pub const FPS: f32 = 30.0;
/// Number of syllable groups (METHOD 3.1: 4x5 + 4x5x5 + 1x4 + 1x5x5).
pub const GROUP_COUNT: usize = 149;
/// The person name stored in the built-in database's entries.
pub const BUILTIN_PERSON: &str = "builtin";

/// A syllable class of Table 3: consonant state -> vowel state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Class {
    /// Visible -> visible.
    A,
    /// Visible -> hidden.
    B,
    /// Hidden -> visible.
    C,
    /// Hidden -> hidden.
    D,
}

/// One of the 14 tongue-motion patterns of Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pattern {
    /// A: /e/.
    E,
    /// A: /th e/.
    The,
    /// A: /t e/.
    Te,
    /// A: /r e/.
    Re,
    /// A: /j e/.
    Je,
    /// B: /th a/.
    Tha,
    /// B: /t a/.
    Ta,
    /// B: /r a/.
    Ra,
    /// B: /j a/.
    Ja,
    /// C: /p e/.
    Pe,
    /// C: /f e/.
    Fe,
    /// C: /k e/.
    Ke,
    /// C: /h e/.
    He,
    /// D: all hidden -> hidden syllables merged.
    D,
}

impl Pattern {
    /// All 14 patterns, A's first.
    pub const ALL: [Pattern; 14] = [
        Pattern::E,
        Pattern::The,
        Pattern::Te,
        Pattern::Re,
        Pattern::Je,
        Pattern::Tha,
        Pattern::Ta,
        Pattern::Ra,
        Pattern::Ja,
        Pattern::Pe,
        Pattern::Fe,
        Pattern::Ke,
        Pattern::He,
        Pattern::D,
    ];

    /// The pattern's class.
    #[must_use]
    pub const fn class(self) -> Class {
        use Pattern::*;
        match self {
            E | The | Te | Re | Je => Class::A,
            Tha | Ta | Ra | Ja => Class::B,
            Pe | Fe | Ke | He => Class::C,
            D => Class::D,
        }
    }

    /// The spelling inside a group name: "e", "the", "te", ... ("" for D).
    #[must_use]
    pub const fn spelling(self) -> &'static str {
        use Pattern::*;
        match self {
            E => "e",
            The => "the",
            Te => "te",
            Re => "re",
            Je => "je",
            Tha => "tha",
            Ta => "ta",
            Ra => "ra",
            Ja => "ja",
            Pe => "pe",
            Fe => "fe",
            Ke => "ke",
            He => "he",
            D => "",
        }
    }

    /// This pattern as written in a group name: `A(te)`, `D`.
    #[must_use]
    pub fn label(self) -> String {
        match self.class() {
            Class::D => "D".into(),
            c => format!("{c:?}({})", self.spelling()),
        }
    }

    fn of_class(class: Class) -> impl Iterator<Item = Pattern> {
        Pattern::ALL.into_iter().filter(move |p| p.class() == class)
    }

    /// The key poses of this pattern: consonant, then vowel.
    #[must_use]
    pub fn key_poses(self) -> Vec<Pose> {
        use Pattern::*;
        match self {
            E => vec![Pose::VOWEL_E],
            The => vec![Pose::DENTAL, Pose::VOWEL_E],
            Te => vec![Pose::ALVEOLAR, Pose::VOWEL_E],
            Re => vec![Pose::RETROFLEX, Pose::VOWEL_E],
            Je => vec![Pose::PALATAL, Pose::VOWEL_E],
            Tha => vec![Pose::DENTAL, Pose::HIDDEN],
            Ta => vec![Pose::ALVEOLAR, Pose::HIDDEN],
            Ra => vec![Pose::RETROFLEX, Pose::HIDDEN],
            Ja => vec![Pose::PALATAL, Pose::HIDDEN],
            Pe | Fe | He => vec![Pose::HIDDEN, Pose::VOWEL_E],
            Ke => vec![Pose::VELAR, Pose::VOWEL_E],
            D => vec![Pose::HIDDEN],
        }
    }
}

/// A syllable group: a sequence of patterns that starts and ends hidden.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Group(pub Vec<Pattern>);

impl Group {
    /// The group's name, e.g. `D,A(te),B(ta)` or `C(pe),A(e),D`.
    #[must_use]
    pub fn name(&self) -> String {
        self.0
            .iter()
            .map(|p| p.label())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Parses a group name; `None` if it is not one of the 149 groups.
    #[must_use]
    pub fn parse(name: &str) -> Option<Group> {
        let mut pats = Vec::new();
        for part in name.split(',') {
            let part = part.trim();
            let p = Pattern::ALL.into_iter().find(|p| p.label() == part)?;
            pats.push(p);
        }
        let g = Group(pats);
        g.is_valid().then_some(g)
    }

    /// Whether the group has one of the four forms `C,(B|D)`, `C,A,(B|D)`,
    /// `D,B`, `D,A,(B|D)` (METHOD 3.1).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        let c: Vec<Class> = self.0.iter().map(|p| p.class()).collect();
        matches!(
            c.as_slice(),
            [Class::C, Class::B | Class::D]
                | [Class::C, Class::A, Class::B | Class::D]
                | [Class::D, Class::B]
                | [Class::D, Class::A, Class::B | Class::D]
        )
    }

    /// The group's per-frame poses: [`FRAMES_PER_GROUP`] frames from hidden
    /// through every pattern's key poses back to hidden.
    ///
    /// The frames are split evenly among the group's slots, one per
    /// pattern, as the tongue plan plays them
    /// ([`Mapping::Slots`](crate::tongue::plan::Mapping::Slots): each slot
    /// over its own syllables), and each slot's key poses lie in its own
    /// share: a visible slot's at a quarter and three quarters of it (its
    /// consonant, then its vowel), a one-pose slot's (/e/) held from a
    /// quarter to three quarters, a hidden (D) slot's held from a tenth to
    /// nine tenths. So a hidden syllable shows the tongue hidden but for
    /// the ends of the moves into and out of its neighbours' poses.
    #[must_use]
    pub fn poses(&self) -> Vec<Pose> {
        let k = self.0.len().max(1) as f32;
        let mut keys = vec![(0.0, Pose::HIDDEN)];
        for (j, p) in self.0.iter().enumerate() {
            let at = |f: f32| (j as f32 + f) / k;
            let poses = p.key_poses();
            if *p == Pattern::D {
                keys.push((at(0.1), Pose::HIDDEN));
                keys.push((at(0.9), Pose::HIDDEN));
            } else if let [pose] = poses.as_slice() {
                keys.push((at(0.25), *pose));
                keys.push((at(0.75), *pose));
            } else {
                let n = poses.len() as f32;
                for (i, pose) in poses.into_iter().enumerate() {
                    keys.push((at((i as f32 + 0.5) / n), pose));
                }
            }
        }
        keys.push((1.0, Pose::HIDDEN));
        animate_timed(&keys, FRAMES_PER_GROUP)
    }
}

/// All 149 syllable groups, in a fixed order: `C,(B|D)`, `C,A,(B|D)`,
/// `D,B`, `D,A,(B|D)`.
#[must_use]
pub fn all_groups() -> Vec<Group> {
    let ends = || Pattern::of_class(Class::B).chain([Pattern::D]);
    let mut out = Vec::with_capacity(GROUP_COUNT);
    for c in Pattern::of_class(Class::C) {
        for e in ends() {
            out.push(Group(vec![c, e]));
        }
    }
    for c in Pattern::of_class(Class::C) {
        for a in Pattern::of_class(Class::A) {
            for e in ends() {
                out.push(Group(vec![c, a, e]));
            }
        }
    }
    for b in Pattern::of_class(Class::B) {
        out.push(Group(vec![Pattern::D, b]));
    }
    for a in Pattern::of_class(Class::A) {
        for e in ends() {
            out.push(Group(vec![Pattern::D, a, e]));
        }
    }
    out
}

/// The names of all 149 groups, in [`all_groups`] order.
#[must_use]
pub fn all_group_names() -> Vec<String> {
    all_groups().iter().map(Group::name).collect()
}

/// Interpolates key poses at times `keys.0` (fractions of the whole, in
/// order from 0 to 1) over `frames` frames, as [`animate`] does between
/// neighbouring keys.
#[must_use]
pub fn animate_timed(keys: &[(f32, Pose)], frames: usize) -> Vec<Pose> {
    match (keys.len(), frames) {
        (_, 0) | (0, _) => return Vec::new(),
        (1, n) => return vec![keys[0].1; n],
        _ => {}
    }
    (0..frames)
        .map(|f| {
            let t = if frames == 1 {
                0.0
            } else {
                f as f32 / (frames - 1) as f32
            };
            let k = keys
                .windows(2)
                .position(|w| t <= w[1].0)
                .unwrap_or(keys.len() - 2);
            let (a, b) = (keys[k], keys[k + 1]);
            let local = if b.0 > a.0 {
                ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            // hold the first sixth and last sixth of each transition
            let s = ((local - 1.0 / 6.0) / (4.0 / 6.0)).clamp(0.0, 1.0);
            let s = s * s * (3.0 - 2.0 * s);
            a.1.lerp(&b.1, s)
        })
        .collect()
}

/// Interpolates key poses over `frames` frames: each key is held for a
/// third of its interval, transitions use smoothstep. The first and last
/// frames are exactly the first and last keys.
#[must_use]
pub fn animate(keys: &[Pose], frames: usize) -> Vec<Pose> {
    let last = keys.len().saturating_sub(1).max(1) as f32;
    let timed: Vec<(f32, Pose)> = keys
        .iter()
        .enumerate()
        .map(|(i, &p)| (i as f32 / last, p))
        .collect();
    animate_timed(&timed, frames)
}

/// One tongue configuration, in crop pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Height of the top of the silhouette (the tip, or the dorsum when the
    /// tip is down), px from the crop's top.
    pub tip_y: f32,
    /// Half-width of the body at the bottom of the cap, px.
    pub half_width: f32,
    /// Length of the tip's taper, px: the outline learned from real
    /// tongues ([`crate::tongue::learn::TongueLook::outline`]) is drawn over
    /// it, which on a real tongue is about 1.2 half-widths; shorter is
    /// blunter.
    pub cap_height: f32,
    /// 0 = the dorsum (upper surface) faces the camera, 1 = the underside.
    pub underside: f32,
    /// Darkening for a tongue deep in the mouth, 0 (lit) to 1 (black).
    pub depth_shade: f32,
    /// Relative doming of the cross-section (1 = round, 0.4 = flat).
    pub doming: f32,
    /// How much the top of the silhouette recedes into the mouth (0 = the
    /// tip faces the camera, 1 = the dorsum curves back into the dark).
    pub recede: f32,
}

impl Pose {
    /// Hidden: low behind the lower teeth, in the mouth's shadow.
    pub const HIDDEN: Pose = Pose {
        tip_y: 172.0,
        half_width: 64.0,
        cap_height: 77.0,
        underside: 0.0,
        depth_shade: 0.45,
        doming: 0.6,
        recede: 0.7,
    };
    /// /k/: body bunched back towards the soft palate, front still low.
    pub const VELAR: Pose = Pose {
        tip_y: 150.0,
        half_width: 58.0,
        cap_height: 70.0,
        underside: 0.0,
        depth_shade: 0.5,
        doming: 1.0,
        recede: 0.9,
    };
    /// /e/: the dorsum in the middle of the mouth, tip behind the lower teeth.
    pub const VOWEL_E: Pose = Pose {
        tip_y: 100.0,
        half_width: 62.0,
        cap_height: 74.0,
        underside: 0.0,
        depth_shade: 0.12,
        doming: 0.8,
        recede: 0.6,
    };
    /// /th/: the tip against (between) the upper teeth, flat and wide.
    pub const DENTAL: Pose = Pose {
        tip_y: 78.0,
        half_width: 60.0,
        cap_height: 72.0,
        underside: 0.0,
        depth_shade: 0.0,
        doming: 0.55,
        recede: 0.0,
    };
    /// /t/: the tip at the alveolar ridge behind the upper teeth; the blade
    /// rises steeply so the underside shows.
    pub const ALVEOLAR: Pose = Pose {
        tip_y: 64.0,
        half_width: 50.0,
        cap_height: 60.0,
        underside: 0.65,
        depth_shade: 0.08,
        doming: 0.75,
        recede: 0.1,
    };
    /// /r/: the tip curled back: the underside faces the camera.
    pub const RETROFLEX: Pose = Pose {
        tip_y: 70.0,
        half_width: 46.0,
        cap_height: 55.0,
        underside: 1.0,
        depth_shade: 0.15,
        doming: 0.9,
        recede: 0.0,
    };
    /// /j/: the front of the dorsum raised to the hard palate: a broad hump.
    pub const PALATAL: Pose = Pose {
        tip_y: 84.0,
        half_width: 66.0,
        cap_height: 79.0,
        underside: 0.0,
        depth_shade: 0.05,
        doming: 1.0,
        recede: 0.35,
    };

    /// Linear interpolation from `self` (t = 0) to `other` (t = 1).
    #[must_use]
    pub fn lerp(&self, other: &Pose, t: f32) -> Pose {
        let l = |a: f32, b: f32| a + (b - a) * t;
        Pose {
            tip_y: l(self.tip_y, other.tip_y),
            half_width: l(self.half_width, other.half_width),
            cap_height: l(self.cap_height, other.cap_height),
            underside: l(self.underside, other.underside),
            depth_shade: l(self.depth_shade, other.depth_shade),
            doming: l(self.doming, other.doming),
            recede: l(self.recede, other.recede),
        }
    }
}

/// The look of the rendered tongue: colours, brightness and texture.
#[derive(Debug, Clone, PartialEq)]
pub struct TongueStyle {
    /// sRGB colour of the dorsum. Default: (153, 98, 103), the mean of the
    /// four labelled tongue photos ([`crate::tongue::learn`]).
    pub dorsum: [u8; 3],
    /// sRGB colour of the underside. Default: (150, 78, 96).
    pub underside: [u8; 3],
    /// Brightness multiplier of the whole tongue (METHOD 5 changes it to
    /// change the mouth's impression). Default: 1.0; valid 0..=3.
    pub brightness: f32,
    /// Strength of the moist specular highlight, 0..=1. Default: 0.15 (the
    /// tongues of the photos and of speech footage show little gloss).
    pub specular: f32,
    /// Strength of the surface texture learned from real tongues
    /// ([`crate::tongue::learn::TongueLook::texture`]), 0..=1. Default: 1.0.
    pub papillae: f32,
    /// Depth of the median groove, 0..=1. Default: 1.0.
    pub groove: f32,
    /// Seed of the texture noise. Default: 1.
    pub seed: u32,
}

impl Default for TongueStyle {
    fn default() -> Self {
        TongueStyle {
            dorsum: [153, 98, 103],
            underside: [150, 78, 96],
            brightness: 1.0,
            specular: 0.15,
            papillae: 1.0,
            groove: 1.0,
            seed: 1,
        }
    }
}

impl TongueStyle {
    /// Checks the parameters' ranges.
    pub fn validate(&self) -> Result<()> {
        let check = |what: &'static str, v: f32, hi: f32| {
            if (0.0..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::Invalid {
                    what,
                    value: v.to_string(),
                    expected: format!("0..={hi}"),
                })
            }
        };
        check("tongue brightness", self.brightness, 3.0)?;
        check("tongue specular strength", self.specular, 1.0)?;
        check("tongue papillae strength", self.papillae, 1.0)?;
        check("tongue groove depth", self.groove, 1.0)
    }
}

impl TongueStyle {
    /// This style with its colours' hue turned by `degrees` (METHOD 5: the
    /// tongue's hue changes the mouth's impression); brightness, saturation
    /// and texture are kept.
    #[must_use]
    pub fn with_hue_shift(mut self, degrees: f32) -> Self {
        for c in [&mut self.dorsum, &mut self.underside] {
            *c = shift_hue(*c, degrees);
        }
        self
    }
}

/// `rgb` with its HSV hue turned by `degrees` (value and saturation kept).
#[must_use]
pub fn shift_hue(rgb: [u8; 3], degrees: f32) -> [u8; 3] {
    let [r, g, b] = rgb.map(|v| f32::from(v) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    if delta <= 0.0 || !degrees.is_finite() {
        return rgb;
    }
    let h = if max == r {
        60.0 * ((g - b) / delta).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    let h = (h + degrees).rem_euclid(360.0);
    let x = delta * (1.0 - ((h / 60.0).rem_euclid(2.0) - 1.0).abs());
    let (r1, g1, b1) = match (h / 60.0) as u32 {
        0 => (delta, x, 0.0),
        1 => (x, delta, 0.0),
        2 => (0.0, delta, x),
        3 => (0.0, x, delta),
        4 => (x, 0.0, delta),
        _ => (delta, 0.0, x),
    };
    [r1, g1, b1].map(|v| ((v + min) * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// Applies a brightness factor and a hue turn to a tongue layer's colours
/// (for tongue databases; the built-in tongue takes them in its style).
pub fn adjust_layer(layer: &mut crate::raster::RgbaImage, brightness: f32, hue_degrees: f32) {
    if brightness == 1.0 && hue_degrees == 0.0 {
        return;
    }
    for p in layer.pixels_mut() {
        if p.0[3] == 0 {
            continue;
        }
        let c = shift_hue([p.0[0], p.0[1], p.0[2]], hue_degrees)
            .map(|v| (f32::from(v) * brightness).round().clamp(0.0, 255.0) as u8);
        p.0[..3].copy_from_slice(&c);
    }
}

fn hash(x: i32, y: i32, seed: u32) -> f32 {
    let mut h = (x as u32)
        .wrapping_mul(0x8da6_b343)
        .wrapping_add((y as u32).wrapping_mul(0xd816_3841))
        .wrapping_add(seed.wrapping_mul(0xcb1a_b31f));
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xff_ffff) as f32 / 16_777_215.0
}

/// Smooth value noise in [0, 1] at scale `cell` px.
fn value_noise(x: f32, y: f32, cell: f32, seed: u32) -> f32 {
    let (fx, fy) = (x / cell, y / cell);
    let (ix, iy) = (fx.floor() as i32, fy.floor() as i32);
    let (tx, ty) = (fx - ix as f32, fy - iy as f32);
    // quintic fade: no visible grid, unlike smoothstep
    let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (sx, sy) = (fade(tx), fade(ty));
    let a = hash(ix, iy, seed);
    let b = hash(ix + 1, iy, seed);
    let c = hash(ix, iy + 1, seed);
    let d = hash(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// Two octaves of value noise in [0, 1].
fn fbm(x: f32, y: f32, cell: f32, seed: u32) -> f32 {
    0.65 * value_noise(x, y, cell, seed)
        + 0.35 * value_noise(x + 17.3, y - 9.1, cell * 0.45, seed ^ 0x3c)
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

fn lin3(c: [u8; 3]) -> [f32; 3] {
    c.map(srgb_to_linear)
}

fn mix3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Side of the square texture tile, canonical crop px: wider than any
/// pose's tongue and taller than the crop, so no pose samples its edge.
const TILE: usize = 256;

/// The surface detail of the built-in tongue, per canonical crop px of the
/// tongue's own frame (x: `TILE / 2` on the midline, y: down from the
/// tip): per sRGB channel, the detail to multiply the colour by one plus.
///
/// It is [`LEARNED`]'s texture synthesised with the filters that measured
/// it: white noise, split into the bands of
/// [`TEXTURE_BANDS`](crate::tongue::learn::TEXTURE_BANDS) by the same box
/// means, each band scaled to the photos' contrast and shared among the
/// channels as the photos share it (pale specks, red hollows). Measured
/// back on a rendered tongue, it gives the photos' figures
/// (`tests/tongue_look.rs`).
struct Texture {
    detail: Vec<[f32; 3]>,
}

impl Texture {
    fn new(seed: u32) -> Texture {
        use crate::raster::filter::box_mean;
        use crate::tongue::learn::TEXTURE_BANDS;
        let noise: Vec<f32> = (0..TILE * TILE)
            .map(|i| hash((i % TILE) as i32, (i / TILE) as i32, seed ^ 0x7e57) - 0.5)
            .collect();
        let mut detail = vec![[0f32; 3]; TILE * TILE];
        for (band, look) in TEXTURE_BANDS.iter().zip(&LEARNED.texture) {
            let inner = box_mean(&noise, TILE, TILE, band.0);
            let outer = box_mean(&noise, TILE, TILE, band.1);
            let f: Vec<f32> = inner.iter().zip(&outer).map(|(a, b)| a - b).collect();
            let n = f.len() as f32;
            let mean = f.iter().sum::<f32>() / n;
            let sd = (f.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n)
                .sqrt()
                .max(1e-9);
            for (d, v) in detail.iter_mut().zip(&f) {
                let z = (v - mean) / sd * look.contrast;
                for (dc, k) in d.iter_mut().zip(look.colour) {
                    *dc += z * k;
                }
            }
        }
        Texture { detail }
    }

    /// The texture of `seed`, built once per seed in the process.
    fn of(seed: u32) -> std::sync::Arc<Texture> {
        use std::sync::{Arc, Mutex, OnceLock};
        type Cache = Mutex<Vec<(u32, Arc<Texture>)>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
        let mut cache = cache
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, t)) = cache.iter().find(|(s, _)| *s == seed) {
            return Arc::clone(t);
        }
        let t = Arc::new(Texture::new(seed));
        cache.push((seed, Arc::clone(&t)));
        t
    }

    /// The detail at `dx` px from the midline and `v` px below the tip,
    /// bilinear, the tile's edge beyond it.
    fn at(&self, dx: f32, v: f32) -> [f32; 3] {
        let fx = (dx + (TILE / 2) as f32).clamp(0.0, (TILE - 1) as f32);
        let fy = v.clamp(0.0, (TILE - 1) as f32);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(TILE - 1), (y0 + 1).min(TILE - 1));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let p = |x: usize, y: usize| self.detail[y * TILE + x];
        let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * tx;
            let bottom = c[k] + (d[k] - c[k]) * tx;
            top + (bottom - top) * ty
        })
    }
}

/// Horizontal centre of the tongue in the crop.
const CENTRE_X: f32 = (CROP_WIDTH as f32 - 1.0) / 2.0;

/// Geometry of one pose: silhouette and height field.
struct Shape {
    pose: Pose,
}

impl Shape {
    /// Half-width of the silhouette at row `y`, or `None` above the top.
    fn half_width(&self, y: f32) -> Option<f32> {
        let p = &self.pose;
        let v = y - p.tip_y;
        if v < 0.0 {
            return None;
        }
        if v < p.cap_height {
            // the cap: a real tongue's outline from its tip, over the
            // pose's cap height
            let along = v / p.cap_height * OUTLINE_REACH;
            Some(p.half_width * LEARNED.outline_at(along) / LEARNED.outline_at(OUTLINE_REACH))
        } else {
            Some(p.half_width)
        }
    }

    /// Coverage in 0..1 (anti-aliased over four rows within the pixel
    /// and 1 px across) and the normalised cross coordinate u in -1..1
    /// and distance down from the top v (px).
    fn sample(&self, x: f32, y: f32) -> Option<(f32, f32, f32)> {
        let dx = x - CENTRE_X;
        let side = |hw: f32| (hw - dx.abs() + 0.5).clamp(0.0, 1.0);
        let cov = [-0.375f32, -0.125, 0.125, 0.375]
            .iter()
            .map(|o| self.half_width(y + o).map_or(0.0, side))
            .sum::<f32>()
            / 4.0;
        if cov <= 0.0 {
            return None;
        }
        let hw = self.half_width(y).unwrap_or(0.0).max(0.5);
        Some((cov, (dx / hw).clamp(-1.0, 1.0), y - self.pose.tip_y))
    }

    /// Height of the surface towards the camera (px), including the groove;
    /// used for normals.
    fn height(&self, x: f32, y: f32, style: &TongueStyle) -> f32 {
        let p = &self.pose;
        let Some(hw) = self.half_width(y) else {
            return 0.0;
        };
        let dx = x - CENTRE_X;
        let u = (dx / hw.max(1.0)).clamp(-1.0, 1.0);
        let v = y - p.tip_y;
        let dome = (1.0 - u * u).max(0.0).sqrt() * p.doming * hw * 0.55;
        // the cap rounds away from the camera near the top edge
        let cap = {
            let t = (v / (p.cap_height * 1.6)).clamp(0.0, 1.0);
            (t * (2.0 - t)).sqrt()
        };
        let dorsum = 1.0 - p.underside;
        // the median groove fades out towards the tip
        let groove_fade = ((v - 8.0) / 30.0).clamp(0.0, 1.0);
        let groove =
            style.groove * dorsum * groove_fade * 1.2 * (-(dx * dx) / (2.0 * 4.0 * 4.0)).exp();
        // the frenulum: a soft vertical fold on the underside
        let frenulum = p.underside
            * ((v - 22.0) / 25.0).clamp(0.0, 1.0)
            * 2.0
            * (-(dx * dx) / (2.0 * 2.0 * 2.0)).exp();
        dome * cap - groove + frenulum
    }
}

/// Where a frame's teeth put the built-in tongue, in crop pixels.
///
/// The poses are drawn for a canonical mouth ([`Placement::CANONICAL`]):
/// upper incisal edge at y = 80, lower at y = 140, the mouth as wide as the
/// working scale's. A pose's height is where its tip sits *between the
/// two edges* (the dental tip just above the upper edge, the /e/ dorsum a
/// little above the middle, the hidden tongue well below the lower edge),
/// so a frame's tongue is placed by mapping that fraction onto the frame's
/// own edges: the tongue is then seen exactly where the teeth leave room
/// for it, in a wide opening as in a narrow one. Its size follows the
/// mouth's width ([`Placement::scale`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Horizontal centre of the tongue.
    pub centre_x: f32,
    /// y of the upper teeth's edge at the centre.
    pub upper_edge: f32,
    /// y of the lower teeth's edge at the centre (at or below the upper).
    pub lower_edge: f32,
    /// Size of the tongue relative to the canonical one.
    pub scale: f32,
}

impl Placement {
    /// The mouth the poses are drawn for.
    pub const CANONICAL: Placement = Placement {
        centre_x: CENTRE_X,
        upper_edge: 80.0,
        lower_edge: 140.0,
        scale: 1.0,
    };

    /// Half the distance between the mouth corners of the canonical mouth,
    /// px: the built-in tongue's body is about 0.9 of the mouth's width.
    pub const CANONICAL_HALF_MOUTH: f32 = 68.0;

    /// The placement for a frame whose teeth edges are `upper` and `lower`
    /// and whose mouth corners are `half_mouth` px from its centre line.
    #[must_use]
    pub fn between(
        upper: crate::raster::Point,
        lower: crate::raster::Point,
        half_mouth: f32,
    ) -> Self {
        Placement {
            centre_x: 0.5 * (upper.x + lower.x),
            upper_edge: upper.y,
            lower_edge: lower.y.max(upper.y),
            scale: (half_mouth / Self::CANONICAL_HALF_MOUTH).clamp(0.25, 4.0),
        }
    }

    /// The frame's y of the top of `pose`'s silhouette.
    #[must_use]
    pub fn tip_y(&self, pose: &Pose) -> f32 {
        let c = Self::CANONICAL;
        let f = (pose.tip_y - c.upper_edge) / (c.lower_edge - c.upper_edge);
        let gap = self.lower_edge - self.upper_edge;
        // Above the upper edge and below the lower one, the pose keeps its
        // canonical distance from that edge (scaled): a tongue tip behind
        // the upper teeth is as far behind them in a narrow opening.
        if f < 0.0 {
            self.upper_edge + (pose.tip_y - c.upper_edge) * self.scale
        } else if f > 1.0 {
            self.lower_edge + (pose.tip_y - c.lower_edge) * self.scale
        } else {
            self.upper_edge + f * gap
        }
    }

    /// The canonical-crop point that `pose` shows at frame pixel `(x, y)`.
    fn canonical_point(&self, pose: &Pose, tip_y: f32, x: f32, y: f32) -> (f32, f32) {
        (
            CENTRE_X + (x - self.centre_x) / self.scale,
            pose.tip_y + (y - tip_y) / self.scale,
        )
    }
}

/// Renders one tongue pose as a 241x201 RGBA layer (straight alpha).
#[must_use]
pub fn render(pose: &Pose, style: &TongueStyle) -> RgbaImage {
    let mut img = RgbaImage::new(CROP_WIDTH, CROP_HEIGHT);
    render_into(pose, style, &mut img);
    img
}

/// Renders into a caller-owned buffer (any size; the tongue is placed as in
/// the 241x201 crop).
pub fn render_into(pose: &Pose, style: &TongueStyle, img: &mut RgbaImage) {
    render_placed_into(pose, style, &Placement::CANONICAL, img);
}

/// Renders `pose` placed by `placement` into a caller-owned buffer.
pub fn render_placed_into(
    pose: &Pose,
    style: &TongueStyle,
    placement: &Placement,
    img: &mut RgbaImage,
) {
    let shape = Shape { pose: *pose };
    let tip_y = placement.tip_y(pose);
    let dorsum_c = lin3(style.dorsum);
    let texture = Texture::of(style.seed);
    let under_c = lin3(style.underside);
    let vein_c = lin3([96, 60, 112]);
    let light = normalize([0.0, -0.45, 1.0]);
    let half = normalize([light[0], light[1], light[2] + 1.0]);
    let seed = style.seed;
    for (x, y, px) in img.enumerate_pixels_mut() {
        let (xf, yf) = placement.canonical_point(pose, tip_y, x as f32, y as f32);
        let Some((cov, u, v)) = shape.sample(xf, yf) else {
            *px = Rgba([0, 0, 0, 0]);
            continue;
        };
        // normal from the height field (the surface's detail is in its
        // colour, as the photos measure it, not in the normal)
        let n_smooth = {
            let hx = shape.height(xf + 0.5, yf, style) - shape.height(xf - 0.5, yf, style);
            let hy = shape.height(xf, yf + 0.5, style) - shape.height(xf, yf - 0.5, style);
            normalize([-hx, -hy, 1.0])
        };
        let diffuse = dot(n_smooth, light).max(0.0);
        let dx = xf - CENTRE_X;
        let under = pose.underside;
        // material colour: the learned layout of real tongues (redder tip
        // and margins, paler coated middle) and their texture, in sRGB
        // ratios (hence the powers of 2.2 in linear light)
        let along = v / (2.0 * pose.half_width).max(1.0);
        let layout = LEARNED.layout_at(u, along);
        let tex = style.papillae * (1.0 - pose.underside);
        let detail = texture.at(dx, v);
        let mut c: [f32; 3] = std::array::from_fn(|k| {
            dorsum_c[k] * (layout[k] * (1.0 + tex * detail[k]).max(0.0)).powf(2.2)
        });
        // underside: smooth, with two lingual veins either side of the middle
        let mut uc = under_c;
        let vein = {
            let side = if dx < 0.0 { 1 } else { 2 };
            let off = 10.0 + 0.1 * v + 3.0 * (value_noise(side as f32 * 50.0, v, 14.0, seed) - 0.5);
            let d = (dx.abs() - off).abs();
            (-(d * d) / (2.0 * 1.1 * 1.1)).exp() * ((v - 14.0) / 24.0).clamp(0.0, 1.0)
        };
        uc = mix3(uc, vein_c, 0.4 * vein);
        c = mix3(c, uc, under);
        // groove darkening
        let groove_line = style.groove
            * (1.0 - under)
            * ((v - 8.0) / 30.0).clamp(0.0, 1.0)
            * (-(dx * dx) / (2.0 * 3.5 * 3.5)).exp();
        c = c.map(|k| k * (1.0 - 0.22 * groove_line));
        // lighting: diffuse + ambient, occlusion at the margins and depth
        let receding = 1.0 - 0.75 * pose.recede * (1.0 - v / 55.0).clamp(0.0, 1.0).powf(1.5);
        let occlusion = (1.0 - 0.7 * u.abs().powi(3)) * (1.0 - pose.depth_shade) * receding;
        let shade = (0.28 + 0.8 * diffuse) * occlusion * style.brightness;
        let mut rgb = c.map(|k| k * shade);
        // moist specular highlight, broken up by noise
        let wet = (fbm(dx, v, 7.0, seed ^ 21) - 0.3).clamp(0.0, 1.0) * 1.4;
        let spec_exp = 60.0 + 40.0 * under;
        let spec = style.specular
            * dot(n_smooth, half).max(0.0).powf(spec_exp)
            * (0.4 + wet)
            * (1.0 - pose.depth_shade)
            * receding
            * style.brightness.min(1.5);
        // a broad wet sheen on top of the tight highlight
        let sheen = 0.25
            * style.specular
            * dot(n_smooth, half).max(0.0).powf(8.0)
            * (1.0 - pose.depth_shade)
            * receding;
        rgb = rgb.map(|k| k + spec * 0.9 + sheen * k.max(0.05));
        *px = Rgba([
            linear_to_srgb(rgb[0]),
            linear_to_srgb(rgb[1]),
            linear_to_srgb(rgb[2]),
            (cov * 255.0).round() as u8,
        ]);
    }
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let l = dot(a, a).sqrt().max(1e-9);
    [a[0] / l, a[1] / l, a[2] / l]
}

/// Renders `groups` and writes them as a tongue database to `path`
/// (atomically, one image at a time). `progress` is called after each
/// group with (groups done, groups total).
pub fn write_database(
    path: &Path,
    groups: &[Group],
    style: &TongueStyle,
    mut progress: impl FnMut(usize, usize),
) -> Result<DbSummary> {
    style.validate()?;
    let description = format!(
        "built-in procedural tongue: {} groups x {FRAMES_PER_GROUP} frames at {FPS} fps; \
         dorsum {:?}, underside {:?}, brightness {}, specular {}, papillae {}, \
         groove {}, seed {}",
        groups.len(),
        style.dorsum,
        style.underside,
        style.brightness,
        style.specular,
        style.papillae,
        style.groove,
        style.seed
    );
    let mut w = DbWriter::create(path, &description)?;
    // One group at a time (memory stays at one group's 60 frames), its
    // frames rendered on all cores.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut frames: Vec<RgbaImage> = Vec::new();
    for (gi, g) in groups.iter().enumerate() {
        let name = g.name();
        let poses = g.poses();
        frames.resize_with(poses.len(), || RgbaImage::new(CROP_WIDTH, CROP_HEIGHT));
        let per = poses.len().div_ceil(threads).max(1);
        std::thread::scope(|scope| {
            for (chunk_poses, chunk_frames) in poses.chunks(per).zip(frames.chunks_mut(per)) {
                scope.spawn(move || {
                    for (pose, img) in chunk_poses.iter().zip(chunk_frames) {
                        render_into(pose, style, img);
                    }
                });
            }
        });
        for (i, img) in frames.iter().enumerate() {
            let mut e = Entry::new(LayerKind::TongueRgba, BUILTIN_PERSON);
            e.group = Some(name.clone());
            e.group_index = Some(i as u32);
            w.push_rgba(e, img)?;
        }
        progress(gi + 1, groups.len());
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hue_shift_turns_the_colour_wheel_and_keeps_value() {
        assert_eq!(shift_hue([255, 0, 0], 120.0), [0, 255, 0]);
        assert_eq!(shift_hue([255, 0, 0], -120.0), [0, 0, 255]);
        assert_eq!(shift_hue([90, 90, 90], 45.0), [90, 90, 90]);
        let pink = [196, 118, 124];
        assert_eq!(shift_hue(pink, 0.0), pink);
        assert_eq!(shift_hue(shift_hue(pink, 30.0), -30.0), pink);
        let turned = shift_hue(pink, 30.0);
        assert_eq!(turned.iter().max(), pink.iter().max(), "value kept");
        assert_ne!(turned, pink);
        let mut layer =
            crate::raster::RgbaImage::from_pixel(2, 1, image::Rgba([196, 118, 124, 255]));
        layer.get_pixel_mut(1, 0).0[3] = 0;
        adjust_layer(&mut layer, 0.5, 0.0);
        assert_eq!(layer.get_pixel(0, 0).0, [98, 59, 62, 255]);
        assert_eq!(
            layer.get_pixel(1, 0).0,
            [196, 118, 124, 0],
            "transparent untouched"
        );
    }

    #[test]
    fn there_are_149_distinct_valid_groups() {
        let groups = all_groups();
        assert_eq!(groups.len(), GROUP_COUNT);
        let names: std::collections::HashSet<String> = groups.iter().map(Group::name).collect();
        assert_eq!(names.len(), GROUP_COUNT);
        for g in &groups {
            assert!(g.is_valid());
            assert_eq!(Group::parse(&g.name()).as_ref(), Some(g));
        }
        assert!(names.contains("D,A(te),B(ta)"));
        assert!(names.contains("C(pe),A(e),D"));
        assert!(names.contains("D,B(ja)"));
        assert!(!names.contains("D,D"));
        assert_eq!(Group::parse("D,D"), None);
        assert_eq!(Group::parse("A(te),B(ta)"), None);
        assert_eq!(Group::parse("D,A(xe),D"), None);
    }

    #[test]
    fn groups_start_and_end_hidden_and_last_two_seconds() {
        for g in all_groups() {
            let poses = g.poses();
            assert_eq!(poses.len(), FRAMES_PER_GROUP);
            assert_eq!(poses[0], Pose::HIDDEN);
            assert_eq!(*poses.last().unwrap(), Pose::HIDDEN);
            let top = poses.iter().map(|p| p.tip_y).fold(f32::MAX, f32::min);
            // every group shows the tongue at some point (each has A, B or C)
            assert!(top < 130.0, "{} never shows the tongue", g.name());
        }
        let secs = FRAMES_PER_GROUP as f32 / FPS;
        assert!((1.5..=2.5).contains(&secs));
    }

    #[test]
    fn each_slot_shows_its_own_poses_in_its_own_third() {
        // D,A(te),D over 60 frames: slots of 20 frames each.
        let g = Group::parse("D,A(te),D").unwrap();
        let poses = g.poses();
        // The hidden slots hold the hidden pose through their middle.
        for f in (2..18).chain(43..58) {
            assert_eq!(poses[f], Pose::HIDDEN, "frame {f}");
        }
        // The visible slot reaches /t/ at a quarter, /e/ at three quarters.
        let near = |f: usize, p: &Pose| (poses[f].tip_y - p.tip_y).abs() < 1.0;
        assert!(near(25, &Pose::ALVEOLAR), "{:?}", poses[25]);
        assert!(near(35, &Pose::VOWEL_E), "{:?}", poses[35]);
        // A B slot goes from its consonant to hidden within its third.
        let b = Group::parse("D,B(ta)").unwrap().poses();
        assert!(
            (b[37].tip_y - Pose::ALVEOLAR.tip_y).abs() < 1.0,
            "{:?}",
            b[37]
        );
        assert!(b[5..25].iter().all(|p| *p == Pose::HIDDEN));
    }

    #[test]
    fn animation_passes_through_every_key() {
        let keys = [Pose::HIDDEN, Pose::RETROFLEX, Pose::VOWEL_E, Pose::HIDDEN];
        let frames = animate(&keys, 60);
        for k in &keys {
            assert!(frames.contains(k), "{k:?} is never reached");
        }
    }

    #[test]
    fn patterns_look_different() {
        let style = TongueStyle::default();
        let r = render(&Pose::RETROFLEX, &style);
        let th = render(&Pose::DENTAL, &style);
        let hidden = render(&Pose::HIDDEN, &style);
        let top_row = |img: &RgbaImage| {
            (0..img.height())
                .find(|&y| (0..img.width()).any(|x| img.get_pixel(x, y)[3] > 128))
                .unwrap()
        };
        assert!(top_row(&th) < 90 && top_row(&hidden) > 160);
        // the underside (/r/) is darker and bluer than the dorsum (/th/)
        let mean = |img: &RgbaImage, y0: u32| {
            let mut s = [0f32; 3];
            let mut n = 0.0;
            for y in y0..y0 + 30 {
                for x in 105..135 {
                    let p = img.get_pixel(x, y);
                    if p[3] == 255 {
                        for c in 0..3 {
                            s[c] += f32::from(p[c]);
                        }
                        n += 1.0;
                    }
                }
            }
            s.map(|v| v / n)
        };
        let (mr, mt) = (mean(&r, 100), mean(&th, 100));
        assert!(mr[0] + mr[1] < mt[0] + mt[1], "{mr:?} vs {mt:?}");
        // brightness is a real parameter
        let bright = render(
            &Pose::DENTAL,
            &TongueStyle {
                brightness: 1.5,
                ..style.clone()
            },
        );
        assert!(mean(&bright, 100)[0] > mt[0] + 10.0);
    }

    #[test]
    fn the_tongue_is_placed_between_the_frames_teeth() {
        let top_row = |img: &RgbaImage| {
            (0..img.height()).find(|&y| (0..img.width()).any(|x| img.get_pixel(x, y)[3] > 128))
        };
        let style = TongueStyle::default();
        // The canonical placement is the plain render.
        let mut a = RgbaImage::new(CROP_WIDTH, CROP_HEIGHT);
        render_placed_into(&Pose::VOWEL_E, &style, &Placement::CANONICAL, &mut a);
        assert_eq!(a, render(&Pose::VOWEL_E, &style));
        // A wide opening lower in the crop: /e/ sits at the same fraction
        // of the gap, and the dental tip at the upper edge.
        let p = Placement {
            centre_x: 100.0,
            upper_edge: 90.0,
            lower_edge: 130.0,
            scale: 0.8,
        };
        let f = (Pose::VOWEL_E.tip_y - 80.0) / 60.0;
        assert!((p.tip_y(&Pose::VOWEL_E) - (90.0 + 40.0 * f)).abs() < 1e-4);
        assert!((p.tip_y(&Pose::DENTAL) - (90.0 - 2.0 * 0.8)).abs() < 1e-4);
        assert!(
            p.tip_y(&Pose::HIDDEN) > 130.0,
            "hidden below the lower teeth"
        );
        let mut b = RgbaImage::new(CROP_WIDTH, CROP_HEIGHT);
        render_placed_into(&Pose::VOWEL_E, &style, &p, &mut b);
        let top = top_row(&b).unwrap() as f32;
        assert!((top - p.tip_y(&Pose::VOWEL_E)).abs() <= 1.5, "{top}");
        // Centred on the teeth and 0.8 as wide.
        let row = |img: &RgbaImage, y: u32| {
            let xs: Vec<u32> = (0..img.width())
                .filter(|&x| img.get_pixel(x, y)[3] > 128)
                .collect();
            (xs[0] as f32, *xs.last().unwrap() as f32)
        };
        let (l, r) = row(&b, top as u32 + 30);
        assert!((0.5 * (l + r) - 100.0).abs() <= 1.0, "{l} {r}");
        let (cl, cr) = row(&a, top_row(&a).unwrap() + 37);
        assert!(
            ((r - l) / (cr - cl) - 0.8).abs() < 0.08,
            "{l} {r} {cl} {cr}"
        );
        // Closed teeth (no gap): /e/ is at the upper edge, behind the teeth.
        let shut = Placement {
            lower_edge: 90.0,
            ..p
        };
        assert!((shut.tip_y(&Pose::VOWEL_E) - 90.0).abs() < 1e-4);
    }

    #[test]
    fn style_is_validated() {
        let bad = TongueStyle {
            brightness: -1.0,
            ..TongueStyle::default()
        };
        assert!(bad.validate().is_err());
        assert!(TongueStyle::default().validate().is_ok());
    }
}
