fn main() {
    let scene = sim::Scene::from_file("assets/scenes/lab.json").unwrap();
    let robot = sim::RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
    let mut m = imitation::Model::load(std::env::args().nth(1).unwrap()).unwrap();
    m.set_body(Some(runtime::body(&scene, &robot).unwrap()));
    let body = m.body().unwrap().clone();
    let a = vocabulary::ActionId(std::env::args().nth(2).unwrap().parse().unwrap());
    let dy: f64 = std::env::args().nth(3).unwrap().parse().unwrap();
    let mut s = [0.0; 9];
    s[1] = dy;
    s[6] = 1.0;
    s[7] = 1.0;
    s[8] = 1.0;
    let blind = m.replay_plan(a).unwrap();
    let ad = m.adapt_plan(a, &s).unwrap().unwrap();
    let off = m.action_offsets(a).unwrap();
    for k in 0..blind.waypoints.len() {
        let qb: [f64; 9] = blind.waypoints[k].as_slice().try_into().unwrap();
        let qa: [f64; 9] = ad.plan.waypoints[k].as_slice().try_into().unwrap();
        let hb = body.hands(&qb);
        let ha = body.hands(&qa);
        println!(
            "state {k} w {:.2}/{:.2} blind L {:?} R {:?}",
            off.states[k].hands[0].weight,
            off.states[k].hands[1].weight,
            hb[0]
                .coords
                .iter()
                .map(|v| (v * 1000.0).round())
                .collect::<Vec<_>>(),
            hb[1]
                .coords
                .iter()
                .map(|v| (v * 1000.0).round())
                .collect::<Vec<_>>()
        );
        println!(
            "        adapted L {:?} R {:?} targets {:?} err {:.2e}",
            ha[0]
                .coords
                .iter()
                .map(|v| (v * 1000.0).round())
                .collect::<Vec<_>>(),
            ha[1]
                .coords
                .iter()
                .map(|v| (v * 1000.0).round())
                .collect::<Vec<_>>(),
            ad.states[k]
                .targets
                .iter()
                .map(|t| t.iter().map(|v| (v * 1000.0).round()).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
            ad.states[k].error_m
        );
        println!(
            "        dq {:?}",
            (0..9)
                .map(|i| ((qa[i] - qb[i]) * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
}
