//! Glottograms of the two-mass model (Childers A10.5.4: the masses drawn as two
//! panels along the length): contact area and EGG of a self-oscillating run.

use phonate_tests::*;

#[test]
fn when_two_mass_schwa_oscillates_expect_panel_contact_area_and_egg() {
    let text = std::fs::read_to_string(graph_path("two_mass_schwa.ron")).unwrap().replace(
        "probes: [",
        r#"probes: [
        (name: "contact_area", node: "glottis", output: "contact_area"),
        (name: "egg", node: "glottis", output: "egg"),"#,
    );
    let g = graph_from_text(&text, &[]);
    let p = run_probes(&g);
    let names: Vec<&str> = g.probes.iter().map(|p| p.name.as_str()).collect();
    let col = |n: &str| &p[names.iter().position(|x| *x == n).unwrap()];
    let (ca, egg, x1, x2) = (col("contact_area"), col("egg"), col("x1"), col("x2"));
    // Closed form with IF72's Q = 1 geometry (A_g0 = 0.05 cm², l_g = 1.4 cm,
    // d1 = 0.25, d2 = 0.05 cm): panel i is in contact when ξ_i = A_g0/(2l_g) + x_i ≤ 0,
    // weighted (D − ξ)/D with D = 0.1 cm (A10.7.2.2); c = l_g(d1·h1 + d2·h2).
    let h = |xi: f64| if xi > 0.0 { 0.0 } else { (0.1 - xi) / 0.1 };
    let xi0 = 0.05 / (2.0 * 1.4);
    let second_half = ca.len() / 2;
    let mut in_contact = 0;
    for i in second_half..ca.len() {
        let c = 1.4 * (0.25 * h(xi0 + x1[i]) + 0.05 * h(xi0 + x2[i]));
        assert!((ca[i] - c).abs() <= 1e-12 * (1.0 + c), "sample {i}: {} vs {c}", ca[i]);
        // EGG = k1/(c + k2), k1 = k2 = 1 cm² (A10.7.3.1).
        assert!((egg[i] - 1.0 / (c + 1.0)).abs() < 1e-12);
        if c > 0.0 {
            in_contact += 1;
        }
    }
    let frac = in_contact as f64 / (ca.len() - second_half) as f64;
    println!("two-mass /ə/: folds in contact {:.1}% of the time, peak contact area {:.4} cm²", 100.0 * frac, ca.iter().cloned().fold(0.0, f64::max));
    // IF72's duty (open) ratio ≈ 0.6 leaves ≈ 40% closed; the contact phase of
    // the panels covers at least the fully closed time (a mass may touch while
    // the other is still open), so it lies between 25% and 60% here.
    assert!((0.25..0.6).contains(&frac), "{frac}");
}
