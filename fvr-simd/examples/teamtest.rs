use std::time::Instant;
fn busy(n: u64) -> u64 {
    let mut x = 1u64;
    for i in 0..n {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
    }
    x
}
fn main() {
    let team = fvr_simd::team::Team::new(2);
    for _ in 0..5 {
        let st = Instant::now();
        let times: Vec<std::sync::Mutex<(f64, f64, String)>> =
            (0..2).map(|_| Default::default()).collect();
        team.run(0..2, |i, _| {
            let a = st.elapsed().as_secs_f64() * 1e3;
            std::hint::black_box(busy(20_000_000));
            let b = st.elapsed().as_secs_f64() * 1e3;
            *times[i].lock().unwrap() = (a, b, format!("{:?}", std::thread::current().name()));
        });
        println!(
            "total {:.3}: {:?}",
            st.elapsed().as_secs_f64() * 1e3,
            times
                .iter()
                .map(|m| m.lock().unwrap().clone())
                .collect::<Vec<_>>()
        );
    }
}
