use pfp_api::Policy;
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let model = pfp_net::Model::load(std::path::Path::new(&args[1]))?;
    let mut p = pfp_net::NetPolicy::new(model);
    let paths = pfp_sim::SimPaths::under(&pfp_app::paths::repo_root());
    let mut env = pfp_sim::Env::new(&paths)?;
    let mut st = env.reset(args[2].parse()?, "train")?;
    while !st.done {
        let obs = env.observation()?;
        let (a, s) = p.act(&obs)?;
        let (o, truth, phase) = pfp_sim::Oracle.act(&env);
        if st.steps % 5 == 0 {
            let s = s.unwrap();
            println!(
                "{:3} {:?} held={} stu={:?} g={} | orc={:?} g={} | cube err {:.1}mm ee-cube pred {:?} true {:?} gp {:.2}",
                st.steps,
                phase,
                st.held,
                a.arm_delta_rad.map(|v| (v * 1000.0).round() / 1000.0),
                a.close_gripper,
                o.arm_delta_rad.map(|v| (v * 1000.0).round() / 1000.0),
                o.close_gripper,
                1000.0 * ((0..3).map(|i| (s.0[i] - truth.0[i]).powi(2)).sum::<f32>()).sqrt(),
                [s.0[9], s.0[10], s.0[11]].map(|v| (v * 1000.0).round()),
                [truth.0[9], truth.0[10], truth.0[11]].map(|v| (v * 1000.0).round()),
                s.0[14]
            );
        }
        st = env.step(a);
    }
    println!("success {}", st.success);
    Ok(())
}
