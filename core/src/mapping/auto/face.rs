//! The face: eyes and jaw, only where names say so, under the head.

use super::Mapper;
use crate::mapping::{
    names::Part,
    profile::{Side, bone},
};

impl Mapper<'_> {
    /// Eyes and jaw: only where names say so, under the head.
    pub(super) fn map_face(&mut self, head: usize) {
        let mut found: Vec<(&'static str, usize, &'static str)> = Vec::new();
        for c in self.subtree(head).skip(1) {
            let n = &self.names[c];
            let near_head = self.s.parent(c).is_some_and(|p| p == head || self.s.parent(p) == Some(head));
            if n.says(Part::Eye) && !n.is_helper() && near_head {
                let side = n.side.or_else(|| {
                    let d = (self.p[c] - self.p[head]).dot(self.lateral);
                    if d.abs() < 1e-6 {
                        None
                    } else if self.guesses_side_sign() * d > 0.0 {
                        Some(Side::Left)
                    } else {
                        Some(Side::Right)
                    }
                });
                match side {
                    Some(Side::Left) => found.push(("leftEye", c, "named eye, under the head")),
                    Some(Side::Right) => found.push(("rightEye", c, "named eye, under the head")),
                    _ => {}
                }
            }
            // Under the head, or under a helper of the head (MakeHuman's `Head/__Jaw/Jaw`).
            // A chin is a face bone (Rigify's, a robot's), not the jaw's pivot.
            let chin = self.s.name(c).to_ascii_lowercase().contains("chin");
            if n.says(Part::Jaw) && !n.is_helper() && near_head && !chin {
                found.push(("jaw", c, "named jaw, under the head"));
            }
        }
        for (name, c, why) in found {
            if bone(name).and_then(|b| self.guesses[b].joint).is_none() {
                self.set(name, Some(c), 0.8, None, why.into());
            }
        }
    }
}
