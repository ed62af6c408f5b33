//! Viterbi search over a graph of HMM states, the one search both modes
//! use: forced alignment (a left-to-right graph of the transcript's
//! phones, optional silences and alternative pronunciations) and phone
//! recognition (a loop over every phone with bigram arcs).
//!
//! # Design
//!
//! Every node is one emitting HMM state with a senone column, a self-loop
//! and arcs from the nodes it can follow; all arcs advance one frame, so
//! the order of nodes within a frame does not matter. Nodes are numbered so
//! that arcs lead forward or stay near: a beam keeps, per frame, only the
//! contiguous window of nodes within `beam` nats of the best, and only the
//! window's back-pointers are stored. A long alignment then costs memory in
//! proportion to its length, not to length times transcript size.

use super::acoustic::SenoneScores;

/// A predecessor marker meaning "the start of the utterance".
pub const START: u32 = u32::MAX;

/// One emitting state.
#[derive(Debug, Clone)]
pub struct Node {
    /// Senone column in the scores.
    pub column: u32,
    /// Self-loop log-probability.
    pub self_lp: f32,
    /// Arcs in: (from node or [`START`], log-probability).
    pub preds: Vec<(u32, f32)>,
    /// Which unit (phone instance) the node belongs to.
    pub unit: u32,
}

/// A search graph.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    /// The nodes.
    pub nodes: Vec<Node>,
    /// Nodes the utterance may end in, with a final log-probability.
    pub finals: Vec<(u32, f32)>,
    /// Arcs lead backwards too (a phone loop): every node stays in the
    /// window.
    pub looped: bool,
}

/// The best path.
#[derive(Debug, Clone)]
pub struct Path {
    /// The unit of every frame.
    pub units: Vec<u32>,
    /// The acoustic cost (nats) of every frame on the path.
    pub frame_cost: Vec<f32>,
    /// Whether the path ends in a final node (else: the best node of the
    /// last frame, the graph could not be completed).
    pub complete: bool,
}

/// Search settings.
#[derive(Debug, Clone, Copy)]
pub struct Search {
    /// Nodes more than this many nats below the frame's best are dropped.
    pub beam: f32,
    /// Weight of the acoustic cost against the graph's log-probabilities.
    pub acoustic_scale: f32,
}

/// The best path through `graph` for `scores`, `None` for no frames or an
/// empty graph.
#[must_use]
pub fn best_path(graph: &Graph, scores: &SenoneScores, search: Search) -> Option<Path> {
    let n = graph.nodes.len();
    let t_max = scores.frames;
    if n == 0 || t_max == 0 {
        return None;
    }
    // reach[i]: the highest node an arc from a node <= i leads to.
    let mut reach: Vec<u32> = (0..n as u32).collect();
    let mut starts_hi = 0u32;
    let mut starts_lo = u32::MAX;
    for (j, node) in graph.nodes.iter().enumerate() {
        for &(from, _) in &node.preds {
            if from == START {
                starts_hi = starts_hi.max(j as u32);
                starts_lo = starts_lo.min(j as u32);
            } else {
                let r = &mut reach[from as usize];
                *r = (*r).max(j as u32);
            }
        }
    }
    if starts_lo == u32::MAX {
        return None;
    }
    for i in 1..n {
        reach[i] = reach[i].max(reach[i - 1]);
    }
    let neg = f32::NEG_INFINITY;
    let mut prev = vec![neg; n];
    let mut cur = vec![neg; n];
    // Back-pointers: per frame, the window start and one entry per node.
    let mut lo_of = Vec::with_capacity(t_max);
    let mut offset = Vec::with_capacity(t_max + 1);
    let mut back: Vec<u32> = Vec::new();
    let (mut lo, mut hi) = (starts_lo as usize, starts_hi as usize);
    let a = search.acoustic_scale;
    for t in 0..t_max {
        let costs = scores.frame(t);
        let (wlo, whi) = if graph.looped {
            (0, n - 1)
        } else if t == 0 {
            (lo, hi)
        } else {
            (lo, reach[hi] as usize)
        };
        lo_of.push(wlo as u32);
        offset.push(back.len());
        let mut best = neg;
        for j in wlo..=whi {
            let node = &graph.nodes[j];
            let (mut s, mut from) = if t == 0 {
                (neg, START)
            } else {
                (prev[j] + node.self_lp, j as u32)
            };
            for &(p, lp) in &node.preds {
                let v = if p == START {
                    if t == 0 {
                        lp
                    } else {
                        continue;
                    }
                } else if t == 0 {
                    continue;
                } else {
                    prev[p as usize] + lp
                };
                if v > s {
                    s = v;
                    from = p;
                }
            }
            if s > neg {
                s -= a * costs[node.column as usize];
            }
            cur[j] = s;
            back.push(from);
            best = best.max(s);
        }
        if best == neg {
            // Nothing reachable (cannot happen with a START node at t = 0).
            return None;
        }
        // Clear the previous window, then shrink the new one to the beam.
        for v in &mut prev[lo..=hi.min(n - 1)] {
            *v = neg;
        }
        let floor = best - search.beam;
        let mut nlo = whi;
        let mut nhi = wlo;
        for (j, v) in cur.iter_mut().enumerate().take(whi + 1).skip(wlo) {
            if *v >= floor {
                nlo = nlo.min(j);
                nhi = nhi.max(j);
            } else {
                *v = neg;
            }
        }
        std::mem::swap(&mut prev, &mut cur);
        lo = nlo;
        hi = nhi;
    }
    offset.push(back.len());
    // The end: the best final node, else the best node.
    let mut end = None;
    let mut end_score = f32::NEG_INFINITY;
    for &(f, lp) in &graph.finals {
        let f = f as usize;
        if (lo..=hi).contains(&f) && prev[f] > f32::NEG_INFINITY && prev[f] + lp > end_score {
            end_score = prev[f] + lp;
            end = Some(f);
        }
    }
    let complete = end.is_some();
    let mut j = match end {
        Some(j) => j,
        None => (lo..=hi).max_by(|&x, &y| prev[x].total_cmp(&prev[y]))?,
    };
    let mut units = vec![0u32; t_max];
    let mut frame_cost = vec![0f32; t_max];
    for t in (0..t_max).rev() {
        let node = &graph.nodes[j];
        units[t] = node.unit;
        frame_cost[t] = scores.frame(t)[node.column as usize];
        let at = offset[t] + (j - lo_of[t] as usize);
        let from = back[at];
        if from == START {
            break;
        }
        j = from as usize;
    }
    Some(Path {
        units,
        frame_cost,
        complete,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scores where column c is cheap in the frames listed for it.
    fn scores(
        frames: usize,
        cheap: &[(u32, std::ops::Range<usize>)],
        width: usize,
    ) -> SenoneScores {
        let mut cost = vec![5.0f32; frames * width];
        for (c, r) in cheap {
            for t in r.clone() {
                cost[t * width + *c as usize] = 0.0;
            }
        }
        SenoneScores::from_costs(frames, width, cost)
    }

    fn chain(columns: &[u32]) -> Graph {
        let mut g = Graph::default();
        for (k, &c) in columns.iter().enumerate() {
            let preds = if k == 0 {
                vec![(START, 0.0)]
            } else {
                vec![(k as u32 - 1, -0.7)]
            };
            g.nodes.push(Node {
                column: c,
                self_lp: -0.7,
                preds,
                unit: k as u32,
            });
        }
        g.finals.push((columns.len() as u32 - 1, 0.0));
        g
    }

    #[test]
    fn a_chain_follows_the_cheap_columns() {
        let s = scores(10, &[(0, 0..3), (1, 3..7), (2, 7..10)], 3);
        let p = best_path(
            &chain(&[0, 1, 2]),
            &s,
            Search {
                beam: 100.0,
                acoustic_scale: 1.0,
            },
        )
        .unwrap();
        assert!(p.complete);
        assert_eq!(p.units, vec![0, 0, 0, 1, 1, 1, 1, 2, 2, 2]);
    }

    #[test]
    fn too_few_frames_gives_an_incomplete_path() {
        let s = scores(2, &[], 3);
        let p = best_path(
            &chain(&[0, 1, 2]),
            &s,
            Search {
                beam: 100.0,
                acoustic_scale: 1.0,
            },
        )
        .unwrap();
        assert!(!p.complete);
        assert_eq!(p.units, vec![0, 1]);
    }
}
