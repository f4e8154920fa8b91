//! Structured inputs: [`Draw`] reads a fuzz input as a stream of choices (bytes, numbers biased
//! toward the values where code breaks), so that a target can build a well-formed document from
//! any input and the fuzzer's mutations change its values rather than its syntax. An exhausted
//! input reads as zeros, so every input is a whole document.

/// Numbers that often take code down: signed zeros, ends of ranges, extremes, subnormals and the
/// non-finite values.
pub const SPECIAL: [f64; 20] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    360.0,
    1e-9,
    1e9,
    1e-300,
    1e300,
    5e-324,
    f64::MIN_POSITIVE,
    f64::EPSILON,
    0.999_999_999_999_999_9,
    f64::MAX,
    -f64::MAX,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// A fuzz input read as choices.
pub struct Draw<'a> {
    data: &'a [u8],
}

impl<'a> Draw<'a> {
    /// Reads `data` from its start.
    pub fn new(data: &'a [u8]) -> Self {
        Draw { data }
    }

    /// The next byte (0 once the input is used up).
    pub fn byte(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&b, rest)) => {
                self.data = rest;
                b
            }
            None => 0,
        }
    }

    /// A choice among `n` (at least 1) options.
    pub fn below(&mut self, n: u8) -> u8 {
        self.byte() % n.max(1)
    }

    /// Whether the next byte is odd.
    pub fn flag(&mut self) -> bool {
        self.byte() & 1 == 1
    }

    /// A float from the next 8 bytes, whatever their bits.
    pub fn raw(&mut self) -> f64 {
        f64::from_le_bytes(std::array::from_fn(|_| self.byte()))
    }

    /// A number: mostly small ones in steps of 1/16, sometimes a [`SPECIAL`] one or any bits.
    pub fn number(&mut self) -> f64 {
        match self.below(8) {
            0..=3 => (f64::from(self.byte()) - 128.0) / 16.0,
            4 | 5 => SPECIAL[usize::from(self.below(SPECIAL.len() as u8))],
            6 => (f64::from(self.byte()) + 1.0) / 32.0,
            _ => self.raw(),
        }
    }

    /// A positive number: mostly in (0, 8], sometimes any [`Draw::number`].
    pub fn positive(&mut self) -> f64 {
        match self.below(8) {
            0..=5 => (f64::from(self.byte()) + 1.0) / 32.0,
            _ => self.number(),
        }
    }

    /// Three numbers.
    pub fn vector(&mut self) -> [f64; 3] {
        [self.number(), self.number(), self.number()]
    }
}

/// `x` as a TOML float: Rust's shortest round-trip form for finite values (which TOML reads back
/// exactly), `nan`, `inf` and `-inf` otherwise.
pub fn toml_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

/// `[x, y, z]` as a TOML array of floats.
pub fn toml_vector(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", toml_number(v[0]), toml_number(v[1]), toml_number(v[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_as_toml_reads_them() {
        assert_eq!(toml_number(1.0), "1.0");
        assert_eq!(toml_number(-0.0), "-0.0");
        assert_eq!(toml_number(5e-324), "5e-324");
        assert_eq!(toml_number(f64::NAN), "nan");
        assert_eq!(toml_number(f64::NEG_INFINITY), "-inf");
        assert_eq!(toml_vector([0.5, 1e300, -2.0]), "[0.5, 1e300, -2.0]");
        for x in SPECIAL.into_iter().filter(|x| x.is_finite()) {
            assert_eq!(toml_number(x).parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x}");
        }
    }

    #[test]
    fn a_used_up_input_reads_as_zeros() {
        let mut draw = Draw::new(&[7, 200]);
        assert_eq!(draw.byte(), 7);
        assert_eq!(draw.below(3), 2);
        assert_eq!(draw.byte(), 0);
        assert_eq!(draw.number(), -8.0, "a zero choice, then byte 0: (0 - 128) / 16");
    }
}
