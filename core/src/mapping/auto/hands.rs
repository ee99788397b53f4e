//! The hands: the finger chains under each hand, the thumb (named, else the chain set apart from
//! the others) and the other fingers ordered across the hand from it (index, middle, ring,
//! little).

use glam::Vec3;

use super::Mapper;
use crate::mapping::{
    names::Part,
    profile::{Side, bone},
};

impl Mapper<'_> {
    /// Fingers: chains from the hand; the thumb is the chain set apart; the others ordered
    /// across the hand from the thumb (index, middle, ring, little).
    pub(super) fn map_fingers(&mut self, side: Side, hand: usize) {
        let prefix = if side == Side::Left { "left" } else { "right" };
        let mut chains = self.finger_chains(hand);
        if chains.is_empty() {
            return;
        }
        self.skip_shared_metacarpals(&mut chains, hand);
        // Where each finger lies: the mean of its joints (knuckles alone cluster when the chains
        // start with metacarpals at the wrist).
        let knuckles: Vec<Vec3> =
            chains.iter().map(|ch| ch.iter().map(|&j| self.p[j]).sum::<Vec3>() / ch.len() as f32).collect();
        let named_thumb = chains.iter().position(|ch| ch.iter().take(2).any(|&j| self.names[j].says(Part::Thumb)));
        let thumb = named_thumb.or_else(|| self.thumb_by_geometry(&chains, &knuckles, hand));
        let thumb_conf = if named_thumb.is_some() {
            0.9
        } else if chains.len() >= 4 {
            0.7
        } else {
            0.45
        };
        if let Some(t) = thumb {
            self.assign_thumb(prefix, &chains[t], thumb_conf);
        }
        self.assign_fingers(prefix, &chains, &knuckles, thumb, hand);
    }

    /// The finger chains under `hand`, trimmed of end markers and zero-length joints at the tip
    /// and of wrist and helper joints at the root.
    fn finger_chains(&self, hand: usize) -> Vec<Vec<usize>> {
        // Finger chains; a shared metacarpal joint with several finger children is skipped.
        let mut chains: Vec<Vec<usize>> = Vec::new();
        for &c in &self.children[hand] {
            if self.helper(c) && self.children[c].is_empty() {
                continue;
            }
            let real: Vec<usize> = self.children[c]
                .iter()
                .copied()
                .filter(|&g| !self.children[g].is_empty() || self.tip[g].is_some() || !self.helper(g))
                .collect();
            if real.len() >= 2 && !self.names[c].says(Part::Thumb) {
                for g in real {
                    chains.push(self.main_path(g));
                }
            } else {
                chains.push(self.main_path(c));
            }
        }
        // Drop trailing end markers and zero-length joints at the tip.
        for ch in &mut chains {
            while ch.len() > 1 {
                let Some(&last) = ch.last() else { break };
                let prev = ch[ch.len() - 2];
                let short = self.p[last].distance(self.p[prev]) < 0.002 * self.h;
                let finger_parts = |j: usize| {
                    self.names[j]
                        .parts
                        .iter()
                        .copied()
                        .filter(|p| matches!(p, Part::Thumb | Part::Index | Part::Middle | Part::Ring | Part::Little))
                        .collect::<Vec<_>>()
                };
                // An end marker: a helper at the tip that names no finger, or only the finger
                // the joint before it names ("Thumb2.L_end" after "Thumb2.L").
                let end_marker =
                    self.helper(last) && (finger_parts(last).is_empty() || finger_parts(last) == finger_parts(prev));
                if end_marker || short {
                    ch.pop();
                } else {
                    break;
                }
            }
        }
        // Joints at the wrist itself (zero-length helpers) and helper joints leading a chain are
        // not finger joints.
        for ch in &mut chains {
            while ch.len() > 1
                && (self.p[ch[0]].distance(self.p[hand]) < 0.004 * self.h
                    || self.helper(ch[0])
                    || self.is_mapped_hand(ch[0]))
            {
                ch.remove(0);
            }
        }
        chains.retain(|c| !c.is_empty());
        chains
    }

    /// Whether `j` is mapped as a hand (a wrist joint, not a forearm the fingers branch from).
    fn is_mapped_hand(&self, j: usize) -> bool {
        ["leftHand", "rightHand"].iter().any(|b| bone(b).is_some_and(|b| self.guesses[b].joint == Some(j)))
    }

    /// Drops the metacarpal that starts chains whose first joints coincide.
    fn skip_shared_metacarpals(&self, chains: &mut [Vec<usize>], hand: usize) {
        // Metacarpals: chains whose first joints coincide (they all start at the wrist) begin
        // with a metacarpal; the finger proper starts after it.
        let starts: Vec<Vec3> = chains.iter().map(|c| self.p[c[0]]).collect();
        let is_wrist = self.is_mapped_hand(hand);
        for (i, ch) in chains.iter_mut().enumerate() {
            let shared = starts.iter().enumerate().any(|(k, s)| k != i && s.distance(starts[i]) < 0.01 * self.h);
            // A shared start well out on the hand (at the knuckles, as far from the wrist as
            // the next joint is from it) is the fingers' first joint, not a metacarpal.
            // (Where the fingers branch from the forearm, there is no wrist to measure from: a
            // shared start there is the wrist's place, and the metacarpals start at it.)
            let d0 = self.p[ch[0]].distance(self.p[hand]);
            let near_wrist = !is_wrist || ch.get(1).is_some_and(|&k| d0 < 0.45 * self.p[k].distance(self.p[hand]));
            if shared && ch.len() >= 2 && d0 > 0.01 * self.h && near_wrist {
                ch.remove(0);
            }
        }
    }

    /// The thumb by geometry: the chain farthest from the others (roots and directions), when
    /// there are two or more chains.
    fn thumb_by_geometry(&self, chains: &[Vec<usize>], knuckles: &[Vec3], hand: usize) -> Option<usize> {
        let knuckle = |k: usize| knuckles[k];
        if chains.len() < 2 {
            return None;
        }
        // The chain farthest from the others (roots and directions).
        (0..chains.len()).max_by(|&a, &b| {
            let iso = |i: usize| -> f32 {
                let others: Vec<Vec3> = (0..chains.len()).filter(|&k| k != i).map(&knuckle).collect();
                let mean = others.iter().copied().sum::<Vec3>() / others.len().max(1) as f32;
                let dir_i = (self.p[*chains[i].last().unwrap_or(&chains[i][0])] - self.p[hand]).normalize_or_zero();
                let dir_o: Vec3 = (0..chains.len())
                    .filter(|&k| k != i)
                    .map(|k| (self.p[*chains[k].last().unwrap_or(&chains[k][0])] - self.p[hand]).normalize_or_zero())
                    .sum::<Vec3>()
                    .normalize_or_zero();
                knuckle(i).distance(mean) / self.h * 20.0 + (1.0 - dir_i.dot(dir_o))
            };
            iso(a).total_cmp(&iso(b))
        })
    }

    /// Sets the thumb's metacarpal, proximal and distal bones from its chain.
    fn assign_thumb(&mut self, prefix: &str, ch: &[usize], thumb_conf: f32) {
        let roles = ["ThumbMetacarpal", "ThumbProximal", "ThumbDistal"];
        for (i, &j) in ch.iter().take(3).enumerate() {
            self.set(
                &format!("{prefix}{}", roles[i]),
                Some(j),
                thumb_conf,
                ch.get(i + 1).copied(),
                format!("thumb: the finger chain set apart from the others, joint {}", i + 1),
            );
        }
    }

    /// Sets the other fingers: ordered across the hand from the thumb, named where names say
    /// which finger; with one chain besides the thumb, none.
    fn assign_fingers(
        &mut self,
        prefix: &str,
        chains: &[Vec<usize>],
        knuckles: &[Vec3],
        thumb: Option<usize>,
        hand: usize,
    ) {
        let knuckle = |k: usize| knuckles[k];
        let mut others: Vec<usize> = (0..chains.len()).filter(|&k| Some(k) != thumb).collect();
        // One chain besides the thumb is a mitten or a finger proxy: which finger it is, nobody
        // can say.
        if others.len() < 2 {
            return;
        }
        // Order across the hand from the thumb side.
        let from = thumb.map_or_else(|| knuckle(others[0]), &knuckle);
        others.sort_by(|&a, &b| knuckle(a).distance(from).total_cmp(&knuckle(b).distance(from)));
        let finger_names: Vec<Option<Part>> = others
            .iter()
            .map(|&k| {
                chains[k].iter().take(2).find_map(|&j| {
                    self.names[j]
                        .parts
                        .iter()
                        .copied()
                        .find(|p| matches!(p, Part::Index | Part::Middle | Part::Ring | Part::Little))
                })
            })
            .collect();
        let order = [("Index", Part::Index), ("Middle", Part::Middle), ("Ring", Part::Ring), ("Little", Part::Little)];
        let slots: Vec<usize> = match others.len() {
            1 => vec![0],
            2 => vec![0, 3],
            3 => vec![0, 1, 3],
            _ => vec![0, 1, 2, 3],
        };
        let geometric_conf = if others.len() == 4 { 0.75 } else { 0.4 };
        for (rank, &k) in others.iter().enumerate().take(4) {
            // Names pick the finger where they say one; else the order across the hand.
            let slot = match finger_names[rank] {
                Some(p) => order.iter().position(|(_, q)| *q == p).unwrap_or(slots[rank.min(slots.len() - 1)]),
                None => slots[rank.min(slots.len() - 1)],
            };
            let conf = if finger_names[rank].is_some() { 0.9 } else { geometric_conf };
            let mut ch = chains[k].clone();
            // A metacarpal starts at the wrist, well before the knuckle.
            if ch.len() >= 4 {
                let d0 = self.p[ch[0]].distance(self.p[hand]);
                let d1 = self.p[ch[1]].distance(self.p[hand]);
                if d0 < 0.45 * d1 {
                    ch.remove(0);
                }
            }
            let roles = ["Proximal", "Intermediate", "Distal"];
            let finger = order[slot].0;
            for (i, &j) in ch.iter().take(3).enumerate() {
                self.set(
                    &format!("{prefix}{finger}{}", roles[i]),
                    Some(j),
                    conf,
                    ch.get(i + 1).copied(),
                    format!("{} finger from the thumb across the hand, joint {}", rank + 1, i + 1),
                );
            }
        }
    }
}
