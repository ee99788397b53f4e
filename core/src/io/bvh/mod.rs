//! BVH (Biovision Hierarchy) text format.

mod euler;
mod number;
mod parse;
mod write;

pub use euler::euler_degrees;
pub use parse::{BvhError, BvhFile, Channel, parse, parse_header, parse_on, sparse_clip};
pub use write::{StreamWriter, write, write_poses};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::quat_angle;
    use glam::Quat;

    const SMALL: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n\tOFFSET 0 90 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\tJOINT Left Up:Leg\r\n\t{\r\n\t\tOFFSET 10 -5 0\r\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 -40 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames: 2\r\nFrame Time: 0.033333\r\n1 90 2 0 0 0 10 20 30\r\n1 91 2 90 0 0 0 0 0\r\n";

    #[test]
    fn parses_names_channels_end_sites() {
        let f = parse(SMALL.as_bytes(), "small").unwrap();
        assert_eq!(f.skeleton.names(), ["Hips", "Left Up:Leg"]);
        assert_eq!(f.channels[1], vec![Channel::Rotation(0), Channel::Rotation(1), Channel::Rotation(2)]);
        assert_eq!(f.skeleton.end_sites()[1], Some(glam::Vec3::new(0.0, -40.0, 0.0)));
        let clip = f.clip.unwrap();
        assert_eq!(clip.frame_count(), 2);
        assert!((clip.frame_rate() - 30.0).abs() < 1e-2);
        let mut pose = f.skeleton.rest_local().to_vec();
        clip.sample(&f.skeleton, 0.0, &mut pose);
        let expect = Quat::from_rotation_x(10f32.to_radians())
            * Quat::from_rotation_y(20f32.to_radians())
            * Quat::from_rotation_z(30f32.to_radians());
        assert!(quat_angle(pose[1].rotation, expect) < 1e-5);
        assert_eq!(pose[0].translation, glam::Vec3::new(1.0, 90.0, 2.0));
    }

    /// The writer picks each joint's channel order by its middle angle, taken from one matrix
    /// element (`sin β = ±M[a][c]`): the same angle the full decomposition gives.
    #[test]
    fn the_middle_angle_is_one_matrix_element() {
        for i in 0..200 {
            let t = i as f32 * 0.37;
            let q = (Quat::from_rotation_x(t.sin() * 3.0)
                * Quat::from_rotation_y((t * 1.7).cos() * 1.5)
                * Quat::from_rotation_z(t * 0.9))
            .normalize();
            let m = glam::Mat3::from_quat(q);
            for order in [[0u8, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
                let full = euler_degrees(q, order)[1].abs();
                let one = m.col(usize::from(order[2]))[usize::from(order[0])].abs().clamp(0.0, 1.0).asin().to_degrees();
                assert!((full - one).abs() < 0.05, "order {order:?}: {full} against {one}");
            }
        }
    }

    #[test]
    fn euler_orders_round_trip() {
        let q = Quat::from_rotation_x(0.3) * Quat::from_rotation_y(-0.7) * Quat::from_rotation_z(1.1);
        for order in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            let e = euler_degrees(q, order);
            let mut back = Quat::IDENTITY;
            for (a, v) in order.iter().zip(e) {
                let r = v.to_radians();
                back *= match a {
                    0 => Quat::from_rotation_x(r),
                    1 => Quat::from_rotation_y(r),
                    _ => Quat::from_rotation_z(r),
                };
            }
            assert!(quat_angle(q, back) < 1e-4, "order {order:?}");
        }
    }

    #[test]
    fn errors_name_the_line() {
        let short = SMALL.replace("1 91 2 90 0 0 0 0 0", "1 91 2 90 0");
        let e = parse(short.as_bytes(), "x").unwrap_err();
        assert_eq!(e.line, 20);
        assert!(e.message.contains("has 5 numbers, expected 9"), "{e}");
        let trunc = &SMALL[..SMALL.len() - 22];
        let e = parse(trunc.as_bytes(), "x").unwrap_err();
        assert!(e.message.contains("ends after 1 of the 2 frames"), "{e}");
        let nan = SMALL.replace("10 20 30", "10 NaN 30");
        assert!(parse(nan.as_bytes(), "x").unwrap_err().message.contains("not finite"));
        let bad_count = SMALL.replace("CHANNELS 3 X", "CHANNELS 4 X");
        let e = parse(bad_count.as_bytes(), "x").unwrap_err();
        assert_eq!(e.line, 9);
        assert!(parse(b"", "x").unwrap_err().message.contains("empty"));
        assert!(parse(b"\x89PNG\r\n\x1a\n", "x").unwrap_err().message.contains("expected HIERARCHY"));
    }

    /// Poses written directly read back as the clip they make, written by `write`: the same
    /// hierarchy and channels, the same numbers up to the last digit.
    #[test]
    fn poses_write_as_their_clip_writes() {
        let f = parse(SMALL.as_bytes(), "small").unwrap();
        let clip = f.clip.as_ref().unwrap();
        let mut poses = Vec::new();
        for fr in 0..clip.frame_count() {
            let mut p = f.skeleton.rest_local().to_vec();
            clip.sample(&f.skeleton, clip.frame_time(fr), &mut p);
            // A turn near gimbal lock for the common order, so the order choice shows.
            p[1].rotation = Quat::from_rotation_x(1.5) * p[1].rotation;
            poses.push(p);
        }
        let made = crate::retarget::poses_to_clip("small", clip.frame_period(), &f.skeleton, &poses).unwrap();
        let (a, b) = (write(&f.skeleton, Some(&made), None), write_poses(&f.skeleton, &poses, clip.frame_period()));
        let (ha, hb) = (a.split("MOTION").next().unwrap(), b.split("MOTION").next().unwrap());
        assert_eq!(ha, hb);
        assert!(ha.matches("Zrotation Xrotation Yrotation").count() < ha.matches("CHANNELS").count(), "{ha}");
        let nums = |t: &str| -> Vec<f32> {
            t.lines()
                .skip_while(|l| !l.starts_with("Frame Time"))
                .skip(1)
                .flat_map(|l| l.split_whitespace().map(|x| x.parse::<f32>().unwrap()).collect::<Vec<_>>())
                .collect()
        };
        let (na, nb) = (nums(&a), nums(&b));
        assert_eq!(na.len(), nb.len());
        for (x, y) in na.iter().zip(&nb) {
            assert!((x - y).abs() <= 1e-4 * x.abs().max(1.0), "{x} against {y}");
        }
        assert!(write_poses(&f.skeleton, &[], 0.1).contains("Frames: 1"));
    }

    #[test]
    fn write_then_read_keeps_positions() {
        let f = parse(SMALL.as_bytes(), "small").unwrap();
        let clip = f.clip.as_ref().unwrap();
        let text = write(&f.skeleton, Some(clip), None);
        let g = parse(text.as_bytes(), "small").unwrap();
        assert_eq!(g.skeleton.names(), f.skeleton.names());
        let gc = g.clip.unwrap();
        assert_eq!(gc.frame_count(), 2);
        let mut a = f.skeleton.rest_local().to_vec();
        let mut b = a.clone();
        for fr in 0..2 {
            clip.sample(&f.skeleton, clip.frame_time(fr), &mut a);
            gc.sample(&g.skeleton, gc.frame_time(fr), &mut b);
            let mut ma = vec![glam::Mat4::IDENTITY; 2];
            let mut mb = ma.clone();
            crate::pose::local_to_model(&f.skeleton, &a, &mut ma);
            crate::pose::local_to_model(&g.skeleton, &b, &mut mb);
            for j in 0..2 {
                assert!(ma[j].w_axis.abs_diff_eq(mb[j].w_axis, 1e-4));
            }
        }
    }
}
