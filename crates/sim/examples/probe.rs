use sim::*;
fn main() -> anyhow::Result<()> {
    let mut scene = Scene::from_file("assets/scenes/lab.json")?;
    if std::env::var("NOTABLE").is_ok() {
        scene.robot.table.top_center[0] = 3.0;
        scene.robot.box_start.xyz[0] = 3.0;
    }
    let model = RobotModel::from_urdf_file(scene.urdf_path())?;
    let mut w = World::new(&scene, &model)?;
    let guard = CollisionGuard::new(&model);
    let rest = w.rest_pose();
    println!("rest q {:?}", w.joint_angles());
    // FK vs rapier
    let fk = model.forward_kinematics(&w.joint_angles());
    let base = w.robot_origin().pose;
    for (l, p) in w.body_poses() {
        let e = (base * fk[l.index()]).translation.vector - p.translation.vector;
        println!("{l}: err {:.2e}", e.norm());
    }
    for _ in 0..120 {
        w.step();
    }
    let q = w.joint_angles();
    println!(
        "after 1 s hold: err {:?}",
        (0..9)
            .map(|i| format!("{:.4}", q[i] - rest[i]))
            .collect::<Vec<_>>()
    );
    println!("box {:?}", w.box_pose().translation.vector);
    // sinusoid tracking
    let mut maxe = [0.0f64; 9];
    let t0 = w.time();
    for k in 0..360 {
        let t = k as f64 / 120.0;
        let mut tgt = rest;
        tgt[1] = 1.5708 - 0.6 * (1.0 - (2.0 * std::f64::consts::PI * 0.5 * t).cos());
        tgt[4] = -0.4363 - 0.4 * (1.0 - (2.0 * std::f64::consts::PI * 0.5 * t).cos());
        tgt[5] = tgt[1];
        tgt[8] = tgt[4];
        tgt[0] = 0.2 * (1.0 - (2.0 * std::f64::consts::PI * 0.5 * t).cos());
        w.command(&tgt)?;
        w.step();
        let q = w.joint_angles();
        for i in 0..9 {
            maxe[i] = maxe[i].max((q[i] - tgt[i]).abs());
        }
        if k % 20 == 0 {
            println!(
                "k {k} tgt1 {:.3} q1 {:.3} cmd1 {:.3} tgt0 {:.3} q0 {:.3}",
                tgt[1],
                q[1],
                w.commanded()[1],
                tgt[0],
                q[0]
            );
        }
    }
    let _ = t0;
    println!(
        "track max err {:?}",
        maxe.iter().map(|e| format!("{:.4}", e)).collect::<Vec<_>>()
    );
    println!("guard free rest {}", guard.is_free(&rest));
    Ok(())
}
