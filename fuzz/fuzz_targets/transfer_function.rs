#![no_main]
//! TransferFunction::parse on arbitrary text; a parsed function must be usable: sorted finite
//! points, and lookups that return finite, non-negative colour and opacity.

use fvr_core::colour::TransferFunction;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(tf) = TransferFunction::parse(text) else {
        return;
    };
    let pts = tf.points();
    assert!(!pts.is_empty() && pts.len() <= fvr_core::colour::MAX_POINTS);
    assert!(pts.windows(2).all(|w| w[0].value < w[1].value));
    let mut probes: Vec<f32> = pts.iter().map(|p| p.value).collect();
    for w in pts.windows(2) {
        probes.push(w[0].value + (w[1].value - w[0].value) * 0.5);
        probes.push(w[0].value * 0.5 + w[1].value * 0.5);
        probes.push(w[0].value * 0.25 + w[1].value * 0.75);
        probes.push(w[0].value * 0.75 + w[1].value * 0.25);
    }
    probes.extend([f32::MIN, f32::MAX, 0.0, -0.0, f32::NAN, f32::INFINITY]);
    for v in probes {
        let (c, a) = tf.lookup(v);
        assert!(
            a.is_finite() && a >= 0.0 && c.iter().all(|x| x.is_finite() && *x >= 0.0),
            "lookup({v}) = ({c:?}, {a}) for {pts:?}"
        );
        for c in 0..3 {
            let e = tf.emission(v, c);
            assert!(
                e.is_finite() && e >= 0.0,
                "emission({v}, {c}) = {e} for {pts:?}"
            );
        }
    }
    // Round trip: the points printed back parse to the same function.
    let mut text = String::new();
    for p in pts {
        text.push_str(&format!(
            "{:?} {:?} {:?} {:?} {:?}\n",
            p.value, p.colour[0], p.colour[1], p.colour[2], p.opacity
        ));
    }
    assert_eq!(TransferFunction::parse(&text).as_ref(), Ok(&tf));
});
