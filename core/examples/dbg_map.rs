fn main() {
    let path = std::env::args().nth(1).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let im = retarget_core::import(&bytes, None, "x", &|_| None).unwrap();
    let pose = im.reference_pose();
    println!("ref pose time {:?}, up {:?} fwd {:?}", pose.time, im.frame.up, im.frame.forward);
    let s = &im.skeleton;
    let up = im.frame.up.vector();
    let lo = pose.positions.iter().map(|p| p.dot(up)).fold(f32::INFINITY, f32::min);
    for j in 0..s.len() {
        let d = s.depths()[j];
        println!("{:3} {}{} h={:.3} p={:.2?}", j, "  ".repeat(d), s.name(j), (pose.positions[j].dot(up) - lo) / im.frame.height, pose.positions[j]);
    }
}
