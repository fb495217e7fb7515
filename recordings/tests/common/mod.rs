//! A minimal C3D writer for tests: the formats the Python writers cannot
//! make (DEC floats) and exact layouts (analog samples, units, NaN).

#![allow(dead_code)]

use recordings::c3d::format::f32_to_dec;

/// One test capture.
pub struct C3d {
    /// 84 Intel, 85 DEC (any other byte to test the refusal).
    pub processor: u8,
    /// Negative: floats; positive: integers times the scale.
    pub scale: f32,
    pub rate: f32,
    pub units: &'static str,
    pub labels: Vec<&'static str>,
    /// Frames × points; `None` is a dropout.
    pub frames: Vec<Vec<Option<[f32; 3]>>>,
    /// Analog values after each frame's points.
    pub analog_per_frame: u16,
}

impl C3d {
    /// Two markers moving along x for `n` frames at 100 Hz, float storage.
    pub fn moving(n: usize) -> Self {
        Self {
            processor: 84,
            scale: -1.0,
            rate: 100.0,
            units: "mm",
            labels: vec!["a", "b"],
            frames: (0..n)
                .map(|f| {
                    let x = 10.0 * f as f32;
                    vec![Some([x, 100.0, -50.0]), Some([x + 20.0, 300.0, 50.0])]
                })
                .collect(),
            analog_per_frame: 0,
        }
    }

    fn float(&self, v: f32) -> [u8; 4] {
        if self.processor == 85 {
            f32_to_dec(v)
        } else {
            v.to_le_bytes()
        }
    }

    pub fn build(&self) -> Vec<u8> {
        let points = self.labels.len() as u16;
        let mut header = vec![0u8; 512];
        header[0] = 2;
        header[1] = 0x50;
        let mut word = |w: usize, bytes: &[u8]| {
            header[2 * (w - 1)..2 * (w - 1) + bytes.len()].copy_from_slice(bytes)
        };
        word(2, &points.to_le_bytes());
        word(3, &self.analog_per_frame.to_le_bytes());
        word(4, &1u16.to_le_bytes());
        word(5, &(self.frames.len() as u16).to_le_bytes());
        word(6, &10u16.to_le_bytes());
        word(7, &self.float(self.scale));
        word(9, &3u16.to_le_bytes());
        word(11, &self.float(self.rate));

        let mut params = vec![0x01, 0x50, 1, self.processor];
        let name = b"POINT";
        params.extend([name.len() as u8, (-1i8) as u8]);
        params.extend(name);
        params.extend(3i16.to_le_bytes());
        params.push(0);
        let mut param = |name: &str, kind: i8, dims: &[u8], data: &[u8]| {
            params.extend([name.len() as u8, 1]);
            params.extend(name.as_bytes());
            let offset = 2 + 1 + 1 + dims.len() + data.len() + 1;
            params.extend((offset as i16).to_le_bytes());
            params.push(kind as u8);
            params.push(dims.len() as u8);
            params.extend(dims);
            params.extend(data);
            params.push(0);
        };
        param("USED", 2, &[], &points.to_le_bytes());
        param("SCALE", 4, &[], &self.float(self.scale));
        param("RATE", 4, &[], &self.float(self.rate));
        param("DATA_START", 2, &[], &3i16.to_le_bytes());
        let width = self.labels.iter().map(|l| l.len()).max().unwrap_or(1);
        let labels: Vec<u8> = self
            .labels
            .iter()
            .flat_map(|l| format!("{l:width$}").into_bytes())
            .collect();
        param("LABELS", -1, &[width as u8, points as u8], &labels);
        param(
            "UNITS",
            -1,
            &[self.units.len() as u8],
            self.units.as_bytes(),
        );
        params.push(0);
        params.resize(512, 0);

        let mut data = Vec::new();
        for frame in &self.frames {
            for point in frame {
                match (point, self.scale < 0.0) {
                    (Some(p), true) => {
                        for v in p.iter().chain(&[0.0]) {
                            data.extend(self.float(*v));
                        }
                    }
                    (None, true) => {
                        for v in [0.0, 0.0, 0.0, -1.0] {
                            data.extend(self.float(v));
                        }
                    }
                    (Some(p), false) => {
                        for v in p {
                            data.extend(((v / self.scale).round() as i16).to_le_bytes());
                        }
                        data.extend(0i16.to_le_bytes());
                    }
                    (None, false) => {
                        for v in [0i16, 0, 0, -1] {
                            data.extend(v.to_le_bytes());
                        }
                    }
                }
            }
            for k in 0..self.analog_per_frame {
                // Analog values that would read as huge coordinates if the
                // reader did not skip them.
                if self.scale < 0.0 {
                    data.extend(self.float(1.0e6 + f32::from(k)));
                } else {
                    data.extend(30_000i16.to_le_bytes());
                }
            }
        }
        data.resize(data.len().div_ceil(512) * 512, 0);
        [header, params, data].concat()
    }
}
