//! Measures the built-in tongue's look ([`innermouth::tongue::learn`]) on
//! the labelled TongueSeg photos of `shared/data/tongue` and prints it.
//!
//! `cargo run --release --example tongue_look [DATA_DIR]`

use innermouth::tongue::learn::{learn, measure_photo};

const PHOTOS: [&str; 4] = ["2018101001_0", "276786_0", "276850_0", "277000_0"];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/data/tongue".into());
    let mut looks = Vec::new();
    for id in PHOTOS {
        let img = image::open(format!("{dir}/tongueseg_{id}_img.png"))?.to_rgb8();
        let mask = image::open(format!("{dir}/tongueseg_{id}_label.png"))?.to_luma8();
        let look = measure_photo(&img, &mask).ok_or("mask too small")?;
        println!("{id}: {look:?}");
        looks.push(look);
    }
    let l = learn(&looks);
    let c = |v: [f32; 3]| format!("[{:.3}, {:.3}, {:.3}]", v[0], v[1], v[2]);
    println!("of_lips: {},", c(l.of_lips));
    println!("layout: [");
    for row in l.layout {
        let cells: Vec<String> = row.iter().map(|&v| c(v)).collect();
        println!("    [{}],", cells.join(", "));
    }
    let outline: Vec<String> = l.outline.iter().map(|v| format!("{v:.3}")).collect();
    println!("],\noutline: [{}],\ntexture: [", outline.join(", "));
    for b in l.texture {
        println!(
            "    Band {{ contrast: {:.4}, colour: {} }},",
            b.contrast,
            c(b.colour)
        );
    }
    println!("],\nphotos: {},", l.photos);
    Ok(())
}
