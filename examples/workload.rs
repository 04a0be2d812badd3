//! Print the task-plan workload of N components (default 1000) as a CLIPS
//! batch file: `cargo run --example workload -- 10000 > w.clp`.

#[path = "../benches/workload.rs"]
mod workload;

fn main() {
    let n = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    print!("{}", workload::workload(n));
}
