use pfp_sim::*;
fn main() {
    let mut env = Env::new(&SimPaths::under(std::path::Path::new("."))).unwrap();
    env.reset(0, "train").unwrap();
    for target in [[0.16, 0.0, 0.16], [0.22, 0.0, 0.10], [0.22, 0.09, 0.015]] {
        let mut q = [0.0; 5];
        for it in 0..300 {
            env.debug_set_arm(q);
            let dq = env.debug_ik(target);
            let lim=[1.919,1.745,1.69,1.658,2.74]; for i in 0..5 { q[i] = (q[i]+dq[i]).clamp(-lim[i], lim[i]); }
            if it % 60 == 0 || it == 299 { println!("{it} q {:?} g {:?} axis {:?}", q.map(|v| (v * 100.0f64).round() / 100.0), env.grasp_point().map(|v| (v * 1000.0f64).round() / 1000.0), env.debug_axis().map(|v| (v * 100.0f64).round() / 100.0)); }
        }
    }
}
