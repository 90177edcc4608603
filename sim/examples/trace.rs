use pfp_sim::*;
fn main() {
    let seed: u64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0);
    let dom = std::env::args().nth(2).unwrap_or("train".into());
    let mut env = Env::new(&SimPaths::under(std::path::Path::new("."))).unwrap();
    let mut st = env.reset(seed, &dom).unwrap();
    let o = Oracle;
    println!("home {:?}", env.arm_qpos());
    while !st.done {
        let (a, _, ph) = o.act(&env);
        st = env.step(a);
        if st.steps % 5 == 0 || st.done {
            let f = |p: [f64;3]| format!("({:.3},{:.3},{:.3})", p[0], p[1], p[2]);
            println!("{:3} {:?} g{} c{} t{} held {} placed {} ax {:?} a {:?}", st.steps, ph, f(env.grasp_point()), f(env.cube_pos()), f(env.target_pos()), st.held, st.placed_steps, env.scene_state().0[12], a.arm_delta_rad);
        }
    }
    println!("success {}", st.success);
}
