//! Small inline-SVG plots for the HTML report: line, point, arrow, bar and band layers on
//! linear axes with "nice" ticks (steps 1, 2, 5 × 10^k), optional equal aspect for maps,
//! and a correlation heat map. The output is well-formed XML (text escaped), so a page
//! holding it parses as XHTML.
//!
//! Written here rather than with plotters: plotters lays out text through a font backend
//! (font-kit and system fonts, or an embedded TTF with ab_glyph), which a self-contained
//! page built on a bare CI machine should not depend on; these plots need no glyph
//! metrics because the browser sets the text.

use std::fmt::Write;

/// Escapes text for XML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A colour for series k (colour-blind-safe palette).
pub fn colour(k: usize) -> &'static str {
    const C: [&str; 8] = [
        "#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00", "#f0e442", "#000000",
    ];
    C[k % C.len()]
}

/// The colour of ground control points on a map.
pub const GCP_COLOUR: &str = "#d55e00";
/// The colour of check points on a map.
pub const CHECK_COLOUR: &str = "#000000";

/// Colours for the strips of a map: distinct from each other and from the GCP and
/// check-point colours.
pub fn strip_colour(k: usize) -> &'static str {
    const C: [&str; 10] = [
        "#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#f0e442", "#8c564b", "#17becf",
        "#7f7f7f", "#bcbd22",
    ];
    C[k % C.len()]
}

/// Width (px) of a text of `chars` characters at font size `size` (sans-serif, generous).
fn text_width(chars: usize, size: f64) -> f64 {
    0.62 * size * chars as f64
}

#[derive(Clone, Debug)]
enum Layer {
    Line {
        pts: Vec<[f64; 2]>,
        colour: String,
        width: f64,
    },
    Points {
        pts: Vec<[f64; 2]>,
        r: f64,
        colour: String,
        hollow: bool,
        square: bool,
    },
    Arrows {
        from: Vec<[f64; 2]>,
        to: Vec<[f64; 2]>,
        colour: String,
    },
    /// (x0, x1, height)
    Bars {
        bars: Vec<[f64; 3]>,
        colour: String,
    },
    /// x ranges shaded over the full height.
    Bands {
        ranges: Vec<[f64; 2]>,
        colour: String,
    },
    HLine {
        y: f64,
        colour: String,
    },
}

/// One plot.
#[derive(Clone, Debug)]
pub struct Plot {
    w: f64,
    h: f64,
    title: String,
    xlabel: String,
    ylabel: String,
    equal: bool,
    layers: Vec<Layer>,
    legend: Vec<(String, String)>,
    note: Option<String>,
}

fn nice_step(range: f64, target: f64) -> f64 {
    if !(range.is_finite() && range > 0.0) {
        return 1.0;
    }
    let raw = range / target;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{:.*}", decimals, v);
    // A value that rounds to zero is "0", never "-0".
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

impl Plot {
    pub fn new(title: &str, xlabel: &str, ylabel: &str) -> Plot {
        Plot {
            w: 640.0,
            h: 360.0,
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            equal: false,
            layers: Vec::new(),
            legend: Vec::new(),
            note: None,
        }
    }

    /// Same scale on both axes (maps).
    pub fn equal_aspect(mut self) -> Plot {
        self.equal = true;
        self.h = 520.0;
        self
    }

    pub fn size(mut self, w: f64, h: f64) -> Plot {
        self.w = w;
        self.h = h;
        self
    }

    pub fn note(mut self, text: &str) -> Plot {
        self.note = Some(text.into());
        self
    }

    fn finite(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
        pts.iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect()
    }

    pub fn line(mut self, pts: &[[f64; 2]], colour: &str, label: Option<&str>) -> Plot {
        self.layers.push(Layer::Line {
            pts: Self::finite(pts),
            colour: colour.into(),
            width: 1.5,
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    pub fn points(mut self, pts: &[[f64; 2]], r: f64, colour: &str, label: Option<&str>) -> Plot {
        self.layers.push(Layer::Points {
            pts: Self::finite(pts),
            r,
            colour: colour.into(),
            hollow: false,
            square: false,
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    /// Hollow circles (`square` = false) or filled squares.
    pub fn markers(
        mut self,
        pts: &[[f64; 2]],
        r: f64,
        colour: &str,
        square: bool,
        label: Option<&str>,
    ) -> Plot {
        self.layers.push(Layer::Points {
            pts: Self::finite(pts),
            r,
            colour: colour.into(),
            hollow: !square,
            square,
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    pub fn arrows(
        mut self,
        from: &[[f64; 2]],
        to: &[[f64; 2]],
        colour: &str,
        label: Option<&str>,
    ) -> Plot {
        self.layers.push(Layer::Arrows {
            from: from.to_vec(),
            to: to.to_vec(),
            colour: colour.into(),
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    pub fn bars(mut self, bars: &[[f64; 3]], colour: &str, label: Option<&str>) -> Plot {
        self.layers.push(Layer::Bars {
            bars: bars.to_vec(),
            colour: colour.into(),
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    pub fn bands(mut self, ranges: &[[f64; 2]], colour: &str, label: Option<&str>) -> Plot {
        self.layers.push(Layer::Bands {
            ranges: ranges.to_vec(),
            colour: colour.into(),
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    pub fn hline(mut self, y: f64, colour: &str, label: Option<&str>) -> Plot {
        self.layers.push(Layer::HLine {
            y,
            colour: colour.into(),
        });
        if let Some(l) = label {
            self.legend.push((l.into(), colour.into()));
        }
        self
    }

    fn extent(&self) -> ([f64; 2], [f64; 2]) {
        let mut x = [f64::INFINITY, f64::NEG_INFINITY];
        let mut y = [f64::INFINITY, f64::NEG_INFINITY];
        // A NaN x adds only y (horizontal lines).
        let mut add = |p: [f64; 2]| {
            if p[1].is_finite() && !p[0].is_infinite() {
                if p[0].is_finite() {
                    x = [x[0].min(p[0]), x[1].max(p[0])];
                }
                y = [y[0].min(p[1]), y[1].max(p[1])];
            }
        };
        for l in &self.layers {
            match l {
                Layer::Line { pts, .. } | Layer::Points { pts, .. } => {
                    pts.iter().for_each(|p| add(*p))
                }
                Layer::Arrows { from, to, .. } => from.iter().chain(to).for_each(|p| add(*p)),
                Layer::Bars { bars, .. } => bars.iter().for_each(|b| {
                    add([b[0], 0.0]);
                    add([b[1], b[2]]);
                }),
                Layer::Bands { .. } | Layer::HLine { .. } => {}
            }
        }
        for l in &self.layers {
            if let Layer::HLine { y: v, .. } = l {
                add([f64::NAN, *v]);
            }
        }
        if !x[0].is_finite() {
            return ([0.0, 1.0], [0.0, 1.0]);
        }
        let pad = |r: [f64; 2]| {
            let d = r[1] - r[0];
            if d <= 0.0 {
                let a = r[0].abs().max(1.0) * 0.05;
                [r[0] - a, r[1] + a]
            } else {
                [r[0] - 0.04 * d, r[1] + 0.04 * d]
            }
        };
        (pad(x), pad(y))
    }

    /// The plot area: margins, size and data ranges (equal aspect applied).
    fn area(&self) -> Area {
        let (ml, mr, mt, mb) = (64.0, 16.0, 30.0, 44.0);
        let (pw, ph) = (self.w - ml - mr, self.h - mt - mb);
        let (mut xr, mut yr) = self.extent();
        if self.equal {
            // Same metres per pixel on both axes: widen the tighter range.
            let sx = (xr[1] - xr[0]) / pw;
            let sy = (yr[1] - yr[0]) / ph;
            if sx > sy {
                let c = (yr[0] + yr[1]) / 2.0;
                yr = [c - sx * ph / 2.0, c + sx * ph / 2.0];
            } else {
                let c = (xr[0] + xr[1]) / 2.0;
                xr = [c - sy * pw / 2.0, c + sy * pw / 2.0];
            }
        }
        Area {
            ml,
            mt,
            pw,
            ph,
            xr,
            yr,
        }
    }

    /// Frame, title, ticks, grid and axis labels.
    fn axes(&self, a: &Area, s: &mut String) {
        let (ml, mt, pw, ph) = (a.ml, a.mt, a.pw, a.ph);
        let _ = write!(
            s,
            r##"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="#ffffff" stroke="#888888"/>"##
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="18" font-size="13" font-weight="bold">{}</text>"#,
            ml,
            esc(&self.title)
        );
        let xs = nice_step(a.xr[1] - a.xr[0], 6.0);
        let ys = nice_step(a.yr[1] - a.yr[0], 5.0);
        let mut v = (a.xr[0] / xs).ceil() * xs;
        while v <= a.xr[1] {
            let x = a.px(v);
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" y1="{mt}" x2="{x:.1}" y2="{:.1}" stroke="#eeeeee"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                mt + ph,
                mt + ph + 14.0,
                fmt_tick(v, xs)
            );
            v += xs;
        }
        let mut v = (a.yr[0] / ys).ceil() * ys;
        while v <= a.yr[1] {
            let y = a.py(v);
            let _ = write!(
                s,
                r##"<line x1="{ml}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#eeeeee"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                ml + pw,
                ml - 4.0,
                y + 4.0,
                fmt_tick(v, ys)
            );
            v += ys;
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            ml + pw / 2.0,
            self.h - 8.0,
            esc(&self.xlabel)
        );
        let _ = write!(
            s,
            r#"<text x="14" y="{:.1}" text-anchor="middle" transform="rotate(-90 14 {:.1})">{}</text>"#,
            mt + ph / 2.0,
            mt + ph / 2.0,
            esc(&self.ylabel)
        );
    }

    /// Legend and note.
    fn legend(&self, a: &Area, s: &mut String) {
        for (k, (label, c)) in self.legend.iter().enumerate() {
            let y = a.mt + 12.0 + 14.0 * k as f64;
            let x = a.ml + a.pw - 150.0;
            let _ = write!(
                s,
                r##"<rect x="{x:.1}" y="{:.1}" width="10" height="10" fill="{c}"/><text x="{:.1}" y="{:.1}" fill="#222222">{}</text>"##,
                y - 9.0,
                x + 14.0,
                y,
                esc(label)
            );
        }
        if let Some(n) = &self.note {
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" text-anchor="end" fill="#555555">{}</text>"##,
                a.ml + a.pw,
                self.h - 8.0,
                esc(n)
            );
        }
    }

    /// The SVG element.
    pub fn render(&self) -> String {
        let a = self.area();
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" class="plot" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11"><title>{t}</title>"#,
            w = self.w,
            h = self.h,
            t = esc(&self.title)
        );
        self.axes(&a, &mut s);
        s += "<g>";
        for l in &self.layers {
            a.layer(l, &mut s);
        }
        s += "</g>";
        self.legend(&a, &mut s);
        s += "</svg>";
        s
    }
}

/// The plot area of a rendered plot: left and top margins, width and height (px), and the
/// data ranges mapped onto it.
struct Area {
    ml: f64,
    mt: f64,
    pw: f64,
    ph: f64,
    xr: [f64; 2],
    yr: [f64; 2],
}

impl Area {
    fn px(&self, x: f64) -> f64 {
        self.ml + (x - self.xr[0]) / (self.xr[1] - self.xr[0]) * self.pw
    }

    fn py(&self, y: f64) -> f64 {
        self.mt + self.ph - (y - self.yr[0]) / (self.yr[1] - self.yr[0]) * self.ph
    }

    /// One layer's SVG elements.
    fn layer(&self, l: &Layer, s: &mut String) {
        let (ml, mt, pw, ph) = (self.ml, self.mt, self.pw, self.ph);
        match l {
            Layer::Bands { ranges, colour } => {
                for r in ranges {
                    let (a, b) = (self.px(r[0]).max(ml), self.px(r[1]).min(ml + pw));
                    if b > a {
                        let _ = write!(
                            s,
                            r#"<rect x="{a:.1}" y="{mt}" width="{:.1}" height="{ph}" fill="{colour}" fill-opacity="0.25"/>"#,
                            b - a
                        );
                    }
                }
            }
            Layer::Bars { bars, colour } => {
                for b in bars {
                    let (x0, x1) = (self.px(b[0]), self.px(b[1]));
                    let (y0, y1) = (self.py(0.0f64.max(self.yr[0])), self.py(b[2]));
                    let _ = write!(
                        s,
                        r##"<rect x="{x0:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}" fill-opacity="0.6" stroke="#ffffff" stroke-width="0.5"/>"##,
                        y1.min(y0),
                        (x1 - x0).max(0.5),
                        (y0 - y1).abs()
                    );
                }
            }
            Layer::Line { pts, colour, width } => {
                if pts.len() > 1 {
                    let d: Vec<String> = pts
                        .iter()
                        .map(|p| format!("{:.1},{:.1}", self.px(p[0]), self.py(p[1])))
                        .collect();
                    let _ = write!(
                        s,
                        r#"<polyline fill="none" stroke="{colour}" stroke-width="{width}" points="{}"/>"#,
                        d.join(" ")
                    );
                }
            }
            Layer::Points {
                pts,
                r,
                colour,
                hollow,
                square,
            } => {
                for p in pts {
                    let (x, y) = (self.px(p[0]), self.py(p[1]));
                    if *square {
                        let _ = write!(
                            s,
                            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}"/>"#,
                            x - r,
                            y - r,
                            2.0 * r,
                            2.0 * r
                        );
                    } else if *hollow {
                        let _ = write!(
                            s,
                            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="none" stroke="{colour}" stroke-width="1.5"/>"#
                        );
                    } else {
                        let _ = write!(
                            s,
                            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{colour}"/>"#
                        );
                    }
                }
            }
            Layer::Arrows { from, to, colour } => {
                for (a, b) in from.iter().zip(to) {
                    let (x0, y0, x1, y1) =
                        (self.px(a[0]), self.py(a[1]), self.px(b[0]), self.py(b[1]));
                    let ang = (y1 - y0).atan2(x1 - x0);
                    let hl = 7.0;
                    let h1 = (x1 - hl * (ang - 0.4).cos(), y1 - hl * (ang - 0.4).sin());
                    let h2 = (x1 - hl * (ang + 0.4).cos(), y1 - hl * (ang + 0.4).sin());
                    let _ = write!(
                        s,
                        r#"<line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{colour}" stroke-width="1.5"/><polygon points="{x1:.1},{y1:.1} {:.1},{:.1} {:.1},{:.1}" fill="{colour}"/>"#,
                        h1.0, h1.1, h2.0, h2.1
                    );
                }
            }
            Layer::HLine { y, colour } => {
                let yy = self.py(*y);
                let _ = write!(
                    s,
                    r#"<line x1="{ml}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{colour}" stroke-dasharray="5,3"/>"#,
                    ml + pw
                );
            }
        }
    }
}

/// A correlation heat map (−1 blue … +1 red) with the values written in the cells.
pub fn heatmap(title: &str, labels: &[String], m: &[Vec<f64>]) -> String {
    let n = labels.len();
    let cell = (640.0 / n.max(1) as f64).clamp(16.0, 52.0);
    // The values in the cells at a size one reads (10–14 px), where a cell holds "-0.00".
    let value_px = (cell / 3.1).clamp(10.0, 14.0);
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let label_w = text_width(longest, 12.0);
    let left = label_w + 12.0;
    let top = 40.0;
    // The x labels are turned by 60°: they reach cos 60° of their length to the right of
    // their column and sin 60° of it below the matrix.
    let (right, bottom) = (label_w * 0.5 + 12.0, label_w * 0.87 + 16.0);
    let (w, h) = (
        left + cell * n as f64 + right.max(20.0),
        top + cell * n as f64 + bottom.max(30.0),
    );
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" class="plot" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="12"><title>{t}</title><text x="{left}" y="18" font-size="13" font-weight="bold">{t}</text>"#,
        t = esc(title)
    );
    for (i, row) in m.iter().enumerate().take(n) {
        for (j, &c) in row.iter().enumerate().take(n) {
            let c = if c.is_finite() {
                c.clamp(-1.0, 1.0)
            } else {
                0.0
            };
            let (r, g, b) = if c >= 0.0 {
                (255.0, 255.0 * (1.0 - c), 255.0 * (1.0 - c))
            } else {
                (255.0 * (1.0 + c), 255.0 * (1.0 + c), 255.0)
            };
            let (x, y) = (left + cell * j as f64, top + cell * i as f64);
            let _ = write!(
                s,
                r##"<rect x="{x:.1}" y="{y:.1}" width="{cell:.1}" height="{cell:.1}" fill="rgb({r:.0},{g:.0},{b:.0})" stroke="#ffffff"/>"##
            );
            if cell >= 31.0 {
                let ink = if c.abs() > 0.6 { "#ffffff" } else { "#000000" };
                let v = format!("{c:.2}");
                let v = if v == "-0.00" { "0.00".to_string() } else { v };
                let _ = write!(
                    s,
                    r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="{value_px:.0}" fill="{ink}">{v}</text>"##,
                    x + cell / 2.0,
                    y + cell / 2.0 + value_px * 0.35,
                );
            }
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 4.0,
            top + cell * (i as f64 + 0.5) + 3.0,
            esc(&labels[i])
        );
    }
    for (j, l) in labels.iter().enumerate() {
        let x = left + cell * (j as f64 + 0.5);
        let y = top + cell * n as f64 + 6.0;
        let _ = write!(
            s,
            r#"<text x="{x:.1}" y="{y:.1}" transform="rotate(60 {x:.1} {y:.1})">{}</text>"#,
            esc(l)
        );
    }
    s += "</svg>";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heatmap_labels_fit_inside_the_picture() {
        let labels: Vec<String> = ["Δt", "shift strip 12 dU/dt", "boresight x", "lever arm z"]
            .map(String::from)
            .to_vec();
        let m = vec![vec![0.5; 4]; 4];
        let svg = heatmap("c", &labels, &m);
        let num = |key: &str, from: usize| -> f64 {
            let i = svg[from..].find(key).unwrap() + from + key.len();
            let j = svg[i..].find('"').unwrap() + i;
            svg[i..j].parse().unwrap()
        };
        let (w, h) = (num("width=\"", 0), num("height=\"", 0));
        let longest = text_width(labels[1].chars().count(), 10.0);
        // Every rotated x label, and the row labels' left edge, inside the picture.
        let mut at = 0;
        while let Some(k) = svg[at..].find("rotate(60 ") {
            let k = at + k + "rotate(60 ".len();
            let end = svg[k..].find(')').unwrap() + k;
            let xy: Vec<f64> = svg[k..end].split(' ').map(|v| v.parse().unwrap()).collect();
            assert!(
                xy[0] + 0.5 * longest <= w,
                "x label leaves the picture: {xy:?}, width {w}"
            );
            assert!(
                xy[1] + 0.87 * longest <= h,
                "x label below the picture: {xy:?}, height {h}"
            );
            at = end;
        }
        let first_rect = num("<rect x=\"", 0);
        assert!(
            first_rect - 4.0 >= longest,
            "row labels need {longest} px, have {first_rect}"
        );
        // Strip colours never take the GCP or check-point colour.
        assert!((0..40).all(|k| strip_colour(k) != GCP_COLOUR && strip_colour(k) != CHECK_COLOUR));
    }

    #[test]
    fn nice_steps_and_escaping() {
        assert_eq!(nice_step(10.0, 5.0), 2.0);
        assert_eq!(nice_step(0.7, 6.0), 0.1);
        assert_eq!(nice_step(3000.0, 6.0), 500.0);
        assert_eq!(esc("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        let svg = Plot::new("t <1>", "x", "y")
            .line(&[[0.0, 0.0], [1.0, 2.0]], colour(0), Some("s&p"))
            .render();
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert!(svg.contains("t &lt;1&gt;") && svg.contains("s&amp;p"));
        assert!(svg.contains("<polyline"));
    }
}
