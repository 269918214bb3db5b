//! The sweep's figures as a reviewer reads them: parsed from the SVG the real `stickslip sweep`
//! writes (small sweeps), checking text sizes, where the legend sits, the ticks and the size.

use crate::support::stickslip;
use std::f64::consts::PI;
use std::path::Path;

/// Runs `sweep ARGS --out DIR` and returns the three SVGs by file name.
fn sweep(dir: &Path, args: &[&str]) -> Vec<(String, String)> {
    let mut all = vec!["sweep"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", dir.to_str().unwrap()]);
    let run = stickslip().args(&all).output();
    run.assert_success();
    ["velocity.svg", "power.svg", "min_normal_force.svg"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read_to_string(dir.join(f)).unwrap()))
        .collect()
}

/// The `<g class=CLASS>` group of a document, if any.
fn group<'a>(doc: &'a roxmltree::Document, class: &str) -> Option<roxmltree::Node<'a, 'a>> {
    doc.descendants()
        .find(|n| n.tag_name().name() == "g" && n.attribute("class") == Some(class))
}

fn texts_of(doc: &roxmltree::Document, class: &str) -> Vec<String> {
    let g = group(doc, class).unwrap_or_else(|| panic!("no {class} group"));
    g.children()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| n.text().unwrap_or("").to_string())
        .collect()
}

fn num(node: roxmltree::Node, attr: &str) -> f64 {
    node.attribute(attr).unwrap().parse().unwrap()
}

/// Every vertex of the data: polyline points, dot centres and cross ends.
fn data_vertices(doc: &roxmltree::Document) -> Vec<(f64, f64)> {
    let data = group(doc, "data").expect("a data group");
    let mut out = Vec::new();
    for n in data.children().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "circle" => out.push((num(n, "cx"), num(n, "cy"))),
            "polyline" => {
                for pair in n.attribute("points").unwrap().split_whitespace() {
                    let (x, y) = pair.split_once(',').unwrap();
                    out.push((x.parse().unwrap(), y.parse().unwrap()));
                }
            }
            "path" => {
                let d = n.attribute("d").unwrap().replace(['M', 'L'], " ");
                let v: Vec<f64> = d.split_whitespace().map(|t| t.parse().unwrap()).collect();
                out.extend(v.chunks(2).map(|c| (c[0], c[1])));
            }
            other => panic!("unexpected {other} in the data"),
        }
    }
    out
}

/// Left, top, right, bottom of the first rectangle of a group.
fn rect_of(doc: &roxmltree::Document, class: &str) -> [f64; 4] {
    let g = group(doc, class).unwrap_or_else(|| panic!("no {class} group"));
    let r = g
        .children()
        .find(|n| n.tag_name().name() == "rect")
        .unwrap();
    let (x, y) = (num(r, "x"), num(r, "y"));
    [x, y, x + num(r, "width"), y + num(r, "height")]
}

/// A tick label as a number, in units of π when it carries π.
fn tick_value(label: &str) -> f64 {
    let l = label.replace('\u{2212}', "-");
    match l.strip_suffix('π') {
        Some("") => 1.0,
        Some("-") => -1.0,
        Some(m) => m.parse().unwrap(),
        None => l.parse().unwrap_or_else(|_| panic!("tick label {label:?}")),
    }
}

/// Labels are distinct, evenly spaced by a round step (1, 2, 2.5 or 5 × 10^k), and written
/// with the same number of decimals.
fn assert_round(labels: &[String], what: &str) {
    assert!(labels.len() >= 3, "{what}: only {labels:?}");
    let v: Vec<f64> = labels.iter().map(|l| tick_value(l)).collect();
    let step = v[1] - v[0];
    for w in v.windows(2) {
        assert!(
            ((w[1] - w[0]) - step).abs() < 1e-9 * step.abs().max(1.0),
            "{what}: {labels:?}"
        );
    }
    let mantissa = step / 10f64.powf(step.log10().floor());
    assert!(
        [1.0, 2.0, 2.5, 5.0]
            .iter()
            .any(|m| (mantissa - m).abs() < 1e-6),
        "{what}: step {step} of {labels:?}"
    );
    let v0 = v[0] / step;
    assert!(
        (v0 - v0.round()).abs() < 1e-6,
        "{what}: {labels:?} not on the step"
    );
    let decimals = |l: &String| l.split_once('.').map_or(0, |(_, d)| d.len());
    if !labels.iter().any(|l| l.contains('π')) {
        assert!(
            labels.iter().all(|l| decimals(l) == decimals(&labels[0])),
            "{labels:?}"
        );
    }
}

#[test]
fn every_text_is_at_least_14_px_at_the_default_size() {
    let dir = tempfile::tempdir().unwrap();
    let svgs = sweep(dir.path(), &["frequency-amplitude", "--steps", "7"]);
    for (file, svg) in svgs {
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let root = doc.root_element();
        assert_eq!(
            (root.attribute("width"), root.attribute("height")),
            (Some("900"), Some("560"))
        );
        let texts: Vec<_> = doc
            .descendants()
            .filter(|n| n.tag_name().name() == "text")
            .collect();
        assert!(texts.len() > 20, "{file}: {} texts", texts.len());
        for t in texts {
            let size = num(t, "font-size");
            assert!(size >= 14.0, "{file}: {:?} at {size} px", t.text());
        }
    }
}

#[test]
fn the_legend_covers_no_data_and_lists_every_series() {
    let dir = tempfile::tempdir().unwrap();
    let svgs = sweep(dir.path(), &["frequency-amplitude", "--steps", "16"]);
    for (file, svg) in svgs {
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let [l, t, r, b] = rect_of(&doc, "legend");
        // Markers reach 5 px from their centre; lines 1 px.
        for (x, y) in data_vertices(&doc) {
            let inside = x > l - 5.0 && x < r + 5.0 && y > t - 5.0 && y < b + 5.0;
            assert!(
                !inside,
                "{file}: data at ({x}, {y}) under the legend {:?}",
                [l, t, r, b]
            );
        }
        let labels = texts_of(&doc, "legend");
        for v in [20, 40, 60, 80, 100, 120, 140, 160] {
            assert!(labels.contains(&format!("{v} V")), "{file}: {labels:?}");
        }
        let frame = rect_of(&doc, "frame");
        let in_frame = l >= frame[0] && r <= frame[2] && t >= frame[1] && b <= frame[3];
        let beside = l > frame[2];
        assert!(
            in_frame || beside,
            "{file}: legend {:?} frame {frame:?}",
            [l, t, r, b]
        );
    }
}

#[test]
fn a_phase_axis_is_ticked_in_multiples_of_pi_and_one_series_has_no_legend() {
    let dir = tempfile::tempdir().unwrap();
    let svgs = sweep(dir.path(), &["phase", "--steps", "9"]);
    for (file, svg) in svgs {
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let x = texts_of(&doc, "x-ticks");
        assert!(
            x.iter().all(|l| l == "0" || l.ends_with('π')),
            "{file}: {x:?}"
        );
        assert_round(&x, &file);
        assert!(
            x.contains(&"π".to_string()) && x.contains(&"2π".to_string()),
            "{x:?}"
        );
        assert!(
            group(&doc, "legend").is_none(),
            "{file}: a legend for one series"
        );
        // The dots sit where their phase says: the first at 0, the last at 2π.
        let frame = rect_of(&doc, "frame");
        let xs: Vec<f64> = group(&doc, "data")
            .unwrap()
            .children()
            .filter(|n| n.tag_name().name() == "circle")
            .map(|n| num(n, "cx"))
            .collect();
        let ticks = group(&doc, "x-ticks").unwrap();
        let tick_x = |label: &str| {
            let n = ticks.children().find(|n| n.text() == Some(label)).unwrap();
            num(n, "x")
        };
        assert!((xs[0] - tick_x("0")).abs() < 0.2 && (xs[8] - tick_x("2π")).abs() < 0.2);
        assert!(xs[0] > frame[0] && xs[8] < frame[2]);
        let half = (tick_x("π") - tick_x("0")) / PI;
        assert!((xs[4] - xs[0] - PI * half).abs() < 0.3, "{xs:?}");
    }
}

#[test]
fn ticks_are_distinct_and_round_and_a_flat_curve_reads_flat() {
    let dir = tempfile::tempdir().unwrap();
    let svgs = sweep(
        dir.path(),
        &["friction", "--from", "0.2", "--to", "1", "--steps", "5"],
    );
    for (file, svg) in &svgs {
        let doc = roxmltree::Document::parse(svg).unwrap();
        assert_round(&texts_of(&doc, "x-ticks"), file);
        assert_round(&texts_of(&doc, "y-ticks"), file);
    }
    // N_min does not depend on μ: its axis spans at least 4 % of its value (about 0.2956 N), its
    // curve lies in the middle third of the plot height.
    let doc = roxmltree::Document::parse(&svgs[2].1).unwrap();
    let y: Vec<f64> = texts_of(&doc, "y-ticks")
        .iter()
        .map(|l| tick_value(l))
        .collect();
    let (lo, hi) = (y[0], y[y.len() - 1]);
    assert!(
        lo < 0.2956 && hi > 0.2956 && hi - lo >= 0.04 * 0.2956,
        "{y:?}"
    );
    let frame = rect_of(&doc, "frame");
    for (_, py) in data_vertices(&doc) {
        let share = (py - frame[1]) / (frame[3] - frame[1]);
        assert!(
            (1.0 / 3.0..2.0 / 3.0).contains(&share),
            "flat curve at {share} of the height"
        );
    }
}

#[test]
fn width_and_height_set_the_figure_size_and_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "phase", "--steps", "5", "--width", "1200", "--height", "700",
    ];
    for (file, svg) in sweep(dir.path(), &args) {
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let root = doc.root_element();
        assert_eq!(root.attribute("width"), Some("1200"), "{file}");
        assert_eq!(root.attribute("height"), Some("700"), "{file}");
        assert!(
            rect_of(&doc, "frame")[2] > 1100.0,
            "{file}: the plot did not widen"
        );
    }
    let out = dir.path().join("bad");
    let run = stickslip()
        .args([
            "sweep",
            "phase",
            "--width",
            "10",
            "--out",
            out.to_str().unwrap(),
        ])
        .output();
    run.assert_exit(2);
    let err = run.stderr_text();
    assert!(err.contains("--width") && err.contains("400"), "{err}");
    assert!(!out.exists(), "bad input wrote {}", out.display());
}

#[test]
fn a_legend_that_fits_in_no_corner_goes_beside_the_plot() {
    use stickslip::report::plots::{line_plot, AxisSpec, Plot, Scale, Series};
    let axis = |name: &str| AxisSpec {
        name: name.into(),
        unit: "m".into(),
        scale: Scale::Linear,
    };
    // Twelve level lines across the whole width leave no corner free.
    let series = (0..12)
        .map(|i| Series {
            label: format!("line {i}"),
            points: (0..=40)
                .map(|k| (f64::from(k), f64::from(i), false))
                .collect(),
            ..Series::default()
        })
        .collect();
    let plot = Plot {
        title: "crowded".into(),
        subtitle: String::new(),
        x: axis("x"),
        y: axis("y"),
        series,
        size: (900, 560),
    };
    let svg = line_plot(&plot);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let legend = rect_of(&doc, "legend");
    let frame = rect_of(&doc, "frame");
    assert!(
        legend[0] > frame[2] && legend[2] <= 900.0,
        "{legend:?} {frame:?}"
    );
    assert_eq!(texts_of(&doc, "legend").len(), 12);
}

#[test]
fn a_band_is_shaded_around_its_curve_in_its_colour() {
    use stickslip::report::plots::{line_plot, AxisSpec, Plot, Scale, Series};
    let axis = |name: &str| AxisSpec {
        name: name.into(),
        unit: "m".into(),
        scale: Scale::Linear,
    };
    let xs = (0..=10).map(f64::from);
    let plot = Plot {
        title: "band".into(),
        subtitle: String::new(),
        x: axis("x"),
        y: axis("y"),
        series: vec![Series {
            label: "curve".into(),
            points: xs.clone().map(|x| (x, x, false)).collect(),
            band: xs.map(|x| (x, x - 1.0, x + 1.0 + 0.1 * x)).collect(),
            ..Series::default()
        }],
        size: (900, 560),
    };
    let svg = line_plot(&plot);
    let data = svg.split("<g class=\"data\">").nth(1).unwrap();
    let data = data.split("</g>").next().unwrap();
    let attr = |element: &str, name: &str| -> String {
        let tail = data.split(element).nth(1).unwrap();
        let value = tail.split(&format!("{name}=\"")).nth(1).unwrap();
        value.split('"').next().unwrap().to_string()
    };
    let pairs = |text: String| -> Vec<(f64, f64)> {
        let pair = |p: &str| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        };
        text.split(' ').map(pair).collect()
    };
    // The band is drawn before (under) the curve, in the curve's colour, translucent.
    assert!(data.find("<polygon").unwrap() < data.find("<polyline").unwrap());
    assert_eq!(attr("<polygon", "fill"), attr("<polyline", "stroke"));
    assert_eq!(attr("<polygon", "fill-opacity"), "0.2");
    let curve = pairs(attr("<polyline", "points"));
    let band = pairs(attr("<polygon", "points"));
    assert_eq!(band.len(), 2 * curve.len());
    for (i, &(x, y)) in curve.iter().enumerate() {
        let (low, high) = (band[i], band[band.len() - 1 - i]);
        assert_eq!((low.0, high.0), (x, x));
        // Pixels grow downwards: the low end is below the curve, the high end above.
        assert!(low.1 > y && high.1 < y, "{x}: {low:?} {y} {high:?}");
    }
    assert!(svg.contains(">p05–p95 band<"));
}

/// Stroke colour and vertices of each polyline of the data group.
type Curves = Vec<(String, Vec<(f64, f64)>)>;
/// Stroke colour and centre of each cross of the data group.
type Crosses = Vec<(String, (f64, f64))>;

fn curves_and_crosses(doc: &roxmltree::Document) -> (Curves, Crosses) {
    let data = group(doc, "data").expect("a data group");
    let (mut curves, mut crosses) = (Vec::new(), Vec::new());
    for n in data.children().filter(|n| n.is_element()) {
        let stroke = n.attribute("stroke").unwrap_or("").to_string();
        let points: Vec<(f64, f64)> = match n.tag_name().name() {
            "polyline" => n.attribute("points").unwrap().split_whitespace().collect(),
            "path" => vec![n.attribute("d").unwrap()],
            _ => continue,
        }
        .into_iter()
        .flat_map(|t| {
            let t = t.replace(['M', 'L', ','], " ");
            let v: Vec<f64> = t.split_whitespace().map(|t| t.parse().unwrap()).collect();
            v.chunks(2).map(|c| (c[0], c[1])).collect::<Vec<_>>()
        })
        .collect();
        if n.tag_name().name() == "polyline" {
            curves.push((stroke, points));
        } else {
            // The first stroke of a cross runs corner to corner: its middle is the centre.
            let centre = (
                0.5 * (points[0].0 + points[1].0),
                0.5 * (points[0].1 + points[1].1),
            );
            crosses.push((stroke, centre));
        }
    }
    (curves, crosses)
}

#[test]
fn a_separated_point_is_a_cross_in_the_colour_of_its_curve() {
    let dir = tempfile::tempdir().unwrap();
    let svgs = sweep(dir.path(), &["frequency-amplitude", "--steps", "7"]);
    for (file, svg) in svgs {
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let (curves, crosses) = curves_and_crosses(&doc);
        assert!(!crosses.is_empty(), "{file}: no separated point drawn");
        for (color, (x, y)) in &crosses {
            let on_its_curve = curves.iter().any(|(c, points)| {
                c == color
                    && points
                        .iter()
                        .any(|p| (p.0 - x).abs() < 0.15 && (p.1 - y).abs() < 0.15)
            });
            assert!(
                on_its_curve,
                "{file}: cross in {color} at ({x}, {y}) on no curve of its colour"
            );
        }
        let mut colors: Vec<&String> = crosses.iter().map(|c| &c.0).collect();
        colors.sort();
        colors.dedup();
        assert!(colors.len() >= 2, "{file}: crosses in {colors:?} only");
        let legend = texts_of(&doc, "legend");
        assert!(
            legend.iter().any(|l| l.starts_with("separated (Nₘᵢₙ ≤ 0)")),
            "{file}: the legend does not say what a cross is: {legend:?}"
        );
    }
}

/// The text between the title and the plot, checked smaller than the title and at least 14 px.
fn subtitle(svg: &str) -> String {
    let doc = roxmltree::Document::parse(svg).unwrap();
    let top = rect_of(&doc, "frame")[1];
    let captions = group(&doc, "captions").unwrap();
    let texts: Vec<_> = captions
        .children()
        .filter(|n| n.has_tag_name("text"))
        .collect();
    let title = texts
        .iter()
        .map(|n| num(*n, "y"))
        .fold(f64::INFINITY, f64::min);
    let title_size = texts
        .iter()
        .find(|n| num(**n, "y") == title)
        .map(|n| num(*n, "font-size"));
    let lines: Vec<_> = texts
        .iter()
        .filter(|n| num(**n, "y") > title && num(**n, "y") < top)
        .collect();
    assert!(!lines.is_empty(), "no subtitle");
    for n in &lines {
        let size = num(**n, "font-size");
        assert!(
            size >= 14.0 && Some(size) < title_size,
            "subtitle at {size} px"
        );
    }
    let words: Vec<&str> = lines.iter().map(|n| n.text().unwrap()).collect();
    words.join(" ")
}

#[test]
fn the_subtitle_names_the_base_design_and_its_values_not_swept() {
    let dir = tempfile::tempdir().unwrap();
    for (_, svg) in sweep(
        &dir.path().join("fv"),
        &["frequency-amplitude", "--steps", "4"],
    ) {
        let s = subtitle(&svg);
        assert!(s.starts_with("base: built-in Table 4 ("), "{s}");
        for part in [
            "M 50 g",
            "mh 14.7 g",
            "mv 3.6 g",
            "μ 0.5",
            "b 150 N·s/m",
            "φ 0.35π rad",
        ] {
            assert!(s.contains(part), "{s}: no {part}");
        }
        // The swept keys are on the axis and in the legend, not in the subtitle.
        assert!(!s.contains(" V 100 V") && !s.contains(" f "), "{s}");
    }
    let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/prototype.toml");
    let args = [
        "phase",
        "--steps",
        "4",
        "--preset",
        preset,
        "--set",
        "damping=200",
    ];
    for (_, svg) in sweep(&dir.path().join("proto"), &args) {
        let s = subtitle(&svg);
        assert!(
            s.starts_with(&format!("base: {preset} with --set (")),
            "{s}"
        );
        for part in [
            "M 30 g",
            "mh 35 g",
            "mv 5 g",
            "b 200 N·s/m",
            "V 100 V",
            "f 6 kHz",
        ] {
            assert!(s.contains(part), "{s}: no {part}");
        }
        assert!(!s.contains('φ'), "{s}: the swept phase in the subtitle");
    }
    // A waveform is named, and its swept key left to the axis.
    let args = [
        "key",
        "--key",
        "horizontal_rise",
        "--from",
        "0.2",
        "--to",
        "0.8",
        "--steps",
        "3",
        "--set",
        "horizontal_shape=sawtooth",
    ];
    for (_, svg) in sweep(&dir.path().join("saw"), &args) {
        let s = subtitle(&svg);
        assert!(s.contains("shape_h sawtooth"), "{s}");
        assert!(!s.contains("rise_h"), "{s}: the swept rise in the subtitle");
    }
}
