//! The packed weight layout of the int8 products, shared by every kernel, and the portable
//! loop over it (the reference the SIMD paths are checked against).
//!
//! Blocks of 16 outputs, and for each group of 4 inputs the 16 outputs' 4 weights side by side
//! (64 bytes): the layout of the x86 VNNI dot-product instruction (`vpdpbusd`).

/// Outputs per block (one 512-bit register of `i32`).
pub(crate) const LANES: usize = 16;
/// Inputs per dot-product step.
pub(crate) const GROUP: usize = 4;
/// Bytes of one packed step: `LANES × GROUP`.
pub(crate) const STEP: usize = LANES * GROUP;

/// An `n_out × k` weight matrix in the packed layout, with `k` split into `parts` equal
/// contiguous parts whose sums are kept apart (conv1 sums each colour channel on its own).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Packed {
    pub(crate) n_out: usize,
    pub(crate) k: usize,
    pub(crate) parts: usize,
    /// Padded part length (a multiple of [`GROUP`]).
    pub(crate) seg: usize,
    /// `[part][block][step][lane][GROUP]`, zero padded.
    pub(crate) data: Vec<i8>,
    /// `[part][block][lane]`: each output's weight sum over one part (0 for padding lanes),
    /// for kernels that shift the activations to signed bytes.
    pub(crate) sums: Vec<i32>,
}

impl Packed {
    /// Packs row-major `w` (`n_out × k`).
    ///
    /// # Panics
    /// If `parts` does not divide `k` or `w` is not `n_out × k`.
    pub(crate) fn new(w: &[i8], n_out: usize, k: usize, parts: usize) -> Self {
        assert!(
            parts > 0 && k.is_multiple_of(parts),
            "k must split into equal parts"
        );
        assert_eq!(w.len(), n_out * k, "weight size");
        let part = k / parts;
        let seg = part.div_ceil(GROUP) * GROUP;
        let blocks = n_out.div_ceil(LANES);
        let steps = seg / GROUP;
        let mut data = vec![0i8; parts * blocks * steps * STEP];
        let mut sums = vec![0i32; parts * blocks * LANES];
        for p in 0..parts {
            for o in 0..n_out {
                let (b, lane) = (o / LANES, o % LANES);
                for i in 0..part {
                    let (s, g) = (i / GROUP, i % GROUP);
                    let v = w[o * k + p * part + i];
                    data[((p * blocks + b) * steps + s) * STEP + lane * GROUP + g] = v;
                    sums[(p * blocks + b) * LANES + lane] += i32::from(v);
                }
            }
        }
        Self {
            n_out,
            k,
            parts,
            seg,
            data,
            sums,
        }
    }

    pub(crate) fn blocks(&self) -> usize {
        self.n_out.div_ceil(LANES)
    }

    /// The same sums by a plain loop over the packed layout.
    pub(crate) fn gemm_portable(&self, x: &[u8], rows: usize, acc: &mut [i32]) {
        let (part, steps, blocks) = (self.k / self.parts, self.seg / GROUP, self.blocks());
        for r in 0..rows {
            for p in 0..self.parts {
                let xr = &x[r * self.k + p * part..][..part];
                for b in 0..blocks {
                    let mut lanes = [0i32; LANES];
                    let w = &self.data[(p * blocks + b) * steps * STEP..][..steps * STEP];
                    for (s, ws) in w.chunks_exact(STEP).enumerate() {
                        for (lane, wl) in ws.chunks_exact(GROUP).enumerate() {
                            for (g, &wv) in wl.iter().enumerate() {
                                let xv = xr.get(s * GROUP + g).copied().unwrap_or(0);
                                lanes[lane] += i32::from(xv) * i32::from(wv);
                            }
                        }
                    }
                    self.store(&lanes, r, p, b, acc);
                }
            }
        }
    }

    #[inline(always)]
    pub(crate) fn store(
        &self,
        lanes: &[i32; LANES],
        r: usize,
        p: usize,
        b: usize,
        acc: &mut [i32],
    ) {
        let first = b * LANES;
        let start = (r * self.parts + p) * self.n_out + first;
        if first + LANES <= self.n_out {
            let dst: &mut [i32; LANES] = (&mut acc[start..start + LANES])
                .try_into()
                .unwrap_or_else(|_| unreachable!("a slice of LANES values"));
            *dst = *lanes;
        } else {
            let n = self.n_out - first;
            acc[start..start + n].copy_from_slice(&lanes[..n]);
        }
    }
}

/// The last, incomplete group of inputs of `x` as one little-endian word, zero padded.
pub(crate) fn tail(x: &[u8]) -> u32 {
    let rest = x.as_chunks::<GROUP>().1;
    let mut g = [0u8; GROUP];
    g[..rest.len()].copy_from_slice(rest);
    u32::from_le_bytes(g)
}

/// Group `s` of the inputs `x` (4 bytes) as one little-endian word, zero padded past the end.
#[inline(always)]
pub(crate) fn group(x: &[u8], s: usize) -> u32 {
    match x.get(s * GROUP..s * GROUP + GROUP) {
        Some(g) => u32::from_le_bytes([g[0], g[1], g[2], g[3]]),
        None => tail(x),
    }
}
