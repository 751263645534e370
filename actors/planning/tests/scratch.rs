use flotilla_planning::*;
fn rect(rows: usize, w: usize) -> String {
    let mut s = String::new();
    for r in 0..rows { if r % 2 == 1 { s.push(' '); } for _ in 0..w { s.push_str("[]"); } s.push('\n'); }
    s
}
#[test]
fn scratch() {
    for (r, w) in [(10, 100), (100, 100), (145, 100)] {
        let bp = Blueprint::parse(&rect(r, w)).unwrap();
        let planner = Planner::new(&bp);
        let mut best = f64::MAX;
        let mut h = 0;
        for _ in 0..10 { let t = std::time::Instant::now(); let p = planner.plan(bp.sites().len() / 2).unwrap(); best = best.min(t.elapsed().as_secs_f64()*1e3); h = p.height; }
        println!("{r}x{w}: plan {best:.2} ms h {h}");
    }
}
