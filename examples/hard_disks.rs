//! Writes the hard disks of tests/common/hard_disks.rs (protrusions of aspect 20–100,
//! spiral ramps, near-degenerate strips, C-shapes whose tips nearly touch) as OBJ, each named
//! `<name>.obj`.
//!
//! Usage: `cargo run --release --example hard_disks -- OUT_DIR`

#[path = "../tests/common/hard_disks.rs"]
mod hard_disks;

#[path = "../tests/common/obj_out.rs"]
mod obj_out;

fn main() -> std::io::Result<()> {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/hard-disks".into()),
    );
    std::fs::create_dir_all(&out)?;
    let mut disks = hard_disks::all();
    // HAND=palm,width,aspect writes that hand alone (to explore the family).
    if let Ok(h) = std::env::var("HAND") {
        let v: Vec<i32> = h
            .split(',')
            .map(|x| x.parse().expect("HAND=palm,width,aspect"))
            .collect();
        disks = vec![(
            format!("hand_p{}_w{}_a{}", v[0], v[1], v[2]),
            hard_disks::hand(v[0], v[1], v[2]),
        )];
    }
    for (name, (p, t)) in disks {
        obj_out::write(&out, &name, &p, &t)?;
    }
    Ok(())
}
