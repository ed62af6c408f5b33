//! Patches, what every search works in: their size and step
//! ([`PATCH_SIZE`], [`PATCH_STEP`]), where they lie in a crop
//! ([`PatchGrid`]), the winner of one patch's search ([`PatchMatch`], with
//! the tie rule all the searches share) and the distance of eq. (3).

/// Side of the square patches in px: 6 px, about a third of a tooth
/// (METHOD.md 4.4).
pub const PATCH_SIZE: usize = 6;

/// Distance between neighbouring patches in px: 3 px, i.e. 50 % overlap
/// (METHOD.md 4.4).
pub const PATCH_STEP: usize = 3;

/// Bytes in one patch row (6 px x RGB).
const ROW: usize = PATCH_SIZE * 3;

/// The winning source of one patch: database crop `image`, displaced by
/// (`dx`, `dy`) from the patch's own position, at `ssd` (eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatchMatch {
    /// Index of the database crop; [`PatchMatch::NONE`]'s for a patch that
    /// was not searched (fully inside the keep mask).
    pub image: u32,
    /// Horizontal displacement in px, within +-R.
    pub dx: i8,
    /// Vertical displacement in px, within +-R.
    pub dy: i8,
    /// Sum over the 36 px and 3 channels of the squared difference.
    pub ssd: u32,
}

impl PatchMatch {
    /// No match (a patch that keeps the input).
    pub const NONE: PatchMatch = PatchMatch {
        image: u32::MAX,
        dx: 0,
        dy: 0,
        ssd: u32::MAX,
    };

    /// Whether this is [`PatchMatch::NONE`].
    #[must_use]
    pub fn is_none(&self) -> bool {
        self.image == u32::MAX
    }

    /// The tie rule: `self` beats `other` if it has less SSD, or equal SSD and
    /// a lower (image, dy, dx).
    #[must_use]
    pub fn better_than(&self, other: &PatchMatch) -> bool {
        (self.ssd, self.image, self.dy, self.dx) < (other.ssd, other.image, other.dy, other.dx)
    }
}

/// Where the patches of a W x H crop are: top-left corners every
/// [`PATCH_STEP`] px, plus one last row/column flush with the border
/// when the step does not land there, so every pixel is covered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PatchGrid {
    /// Left edges of the patch columns.
    pub xs: Vec<usize>,
    /// Top edges of the patch rows.
    pub ys: Vec<usize>,
}

impl PatchGrid {
    /// The grid for a crop of `width x height` (both at least the patch size).
    #[must_use]
    pub fn new(width: usize, height: usize) -> Self {
        PatchGrid {
            xs: positions(width),
            ys: positions(height),
        }
    }

    /// Number of patches.
    #[must_use]
    pub fn len(&self) -> usize {
        self.xs.len() * self.ys.len()
    }

    /// Never true.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Top-left corner of patch `p` (row-major patch index).
    #[must_use]
    pub fn corner(&self, p: usize) -> (usize, usize) {
        (self.xs[p % self.xs.len()], self.ys[p / self.xs.len()])
    }
}

fn positions(len: usize) -> Vec<usize> {
    let last = len - PATCH_SIZE;
    let mut v: Vec<usize> = (0..=last).step_by(PATCH_STEP).collect();
    if *v.last().expect("len >= PATCH_SIZE") != last {
        v.push(last);
    }
    v
}

/// SSD of the 6x6 patch at (x, y) of `a` and at (x + dx, y + dy) of `b`, both
/// interleaved RGB of `width` px rows. The caller keeps both inside.
#[inline]
pub(crate) fn patch_ssd(
    a: &[u8],
    b: &[u8],
    width: usize,
    x: usize,
    y: usize,
    dx: isize,
    dy: isize,
) -> u32 {
    let mut s = 0u32;
    for r in 0..PATCH_SIZE {
        let ia = ((y + r) * width + x) * 3;
        let ib = (((y + r) as isize + dy) as usize * width + (x as isize + dx) as usize) * 3;
        for (&p, &q) in a[ia..ia + PATCH_SIZE * 3]
            .iter()
            .zip(&b[ib..ib + PATCH_SIZE * 3])
        {
            let d = i32::from(p) - i32::from(q);
            s += (d * d) as u32;
        }
    }
    s
}

/// The query patch as 108 contiguous bytes.
#[inline(always)]
pub(crate) fn gather(input: &[u8], w: usize, x: usize, y: usize, q: &mut [u8; 108]) {
    for r in 0..PATCH_SIZE {
        let s = ((y + r) * w + x) * 3;
        q[r * ROW..(r + 1) * ROW].copy_from_slice(&input[s..s + ROW]);
    }
}
