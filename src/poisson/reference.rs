//! The blend solved densely, in f64, pixel by pixel from the equations of
//! the module docs: the obviously-right oracle the solver is tested against
//! (small regions only).

use crate::raster::{GrayImage, RgbImage};

/// The unknowns' values of a blend as f64, solved densely by Gaussian
/// elimination: the test oracle (small regions only). Returns the blended
/// frame without rounding, as `(x, y, [r, g, b])` per region pixel.
#[doc(hidden)]
pub fn dense_reference(
    frame: &RgbImage,
    source: &RgbImage,
    origin: (i32, i32),
    mask: &GrayImage,
    mixed: bool,
) -> Vec<(u32, u32, [f64; 3])> {
    let (fw, fh) = (i64::from(frame.width()), i64::from(frame.height()));
    let org = (i64::from(origin.0), i64::from(origin.1));
    let src = |x: i64, y: i64| -> Option<[u8; 3]> {
        let (sx, sy) = (x - org.0, y - org.1);
        (sx >= 0 && sy >= 0 && sx < i64::from(source.width()) && sy < i64::from(source.height()))
            .then(|| source.get_pixel(sx as u32, sy as u32).0)
    };
    let inside = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && x < fw
            && y < fh
            && src(x, y).is_some()
            && mask.get_pixel((x - org.0) as u32, (y - org.1) as u32).0[0] >= 128
    };
    let mut idx = std::collections::HashMap::new();
    let mut pts = Vec::new();
    for y in 0..fh {
        for x in 0..fw {
            if inside(x, y) {
                idx.insert((x, y), pts.len());
                pts.push((x, y));
            }
        }
    }
    let n = pts.len();
    let mut out: Vec<(u32, u32, [f64; 3])> = pts
        .iter()
        .map(|&(x, y)| (x as u32, y as u32, [0.0; 3]))
        .collect();
    for ch in 0..3 {
        let mut a = vec![vec![0.0f64; n + 1]; n];
        for (r, &(x, y)) in pts.iter().enumerate() {
            let sp = src(x, y).expect("inside")[ch] as f64;
            let tp = frame.get_pixel(x as u32, y as u32).0[ch] as f64;
            for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (qx, qy) = (x + dx, y + dy);
                if qx < 0 || qy < 0 || qx >= fw || qy >= fh {
                    continue;
                }
                a[r][r] += 1.0;
                let tq = frame.get_pixel(qx as u32, qy as u32).0[ch] as f64;
                let v = match src(qx, qy) {
                    Some(s) => {
                        let ds = sp - s[ch] as f64;
                        if mixed && (tp - tq).abs() > ds.abs() {
                            tp - tq
                        } else {
                            ds
                        }
                    }
                    None => tp - tq,
                };
                a[r][n] += v;
                match idx.get(&(qx, qy)) {
                    Some(&q) => a[r][q] -= 1.0,
                    None => a[r][n] += tq,
                }
            }
        }
        // Gaussian elimination with partial pivoting.
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&i, &j| {
                    a[i][col]
                        .abs()
                        .partial_cmp(&a[j][col].abs())
                        .expect("finite")
                })
                .expect("rows");
            a.swap(col, piv);
            let d = a[col][col];
            for r in 0..n {
                if r != col && a[r][col] != 0.0 {
                    let f = a[r][col] / d;
                    for k in col..=n {
                        a[r][k] -= f * a[col][k];
                    }
                }
            }
        }
        for r in 0..n {
            out[r].2[ch] = a[r][n] / a[r][r];
        }
    }
    out
}
