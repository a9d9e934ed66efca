//! Sparse matrices in compressed sparse row form, their products and the block matrix–vector product.

/// A square or rectangular sparse matrix in CSR form (`cols` ascending within a row).
#[derive(Debug, Clone, Default)]
pub struct Csr {
    pub rows: usize,
    pub cols_count: usize,
    pub offsets: Vec<u32>,
    pub cols: Vec<u32>,
    pub vals: Vec<f64>,
}

impl Csr {
    /// The entries of row `i` as `(column, value)`.
    #[inline]
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (s, e) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        self.cols[s..e].iter().zip(&self.vals[s..e]).map(|(&c, &v)| (c as usize, v))
    }

    /// The diagonal (0 where a row has no diagonal entry).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.rows).map(|i| self.row(i).find(|&(c, _)| c == i).map_or(0.0, |(_, v)| v)).collect()
    }

    /// Adds `value` to the diagonal entry of row `i` (which must be stored).
    pub fn add_to_diagonal(&mut self, i: usize, value: f64) {
        let (s, e) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        if let Some(q) = (s..e).find(|&q| self.cols[q] as usize == i) {
            self.vals[q] += value;
        }
    }

    /// `Aᵀ`.
    pub fn transpose(&self) -> Csr {
        let mut counts = vec![0u32; self.cols_count + 1];
        for &c in &self.cols {
            counts[c as usize + 1] += 1;
        }
        for k in 0..self.cols_count {
            counts[k + 1] += counts[k];
        }
        let mut next = counts.clone();
        let mut cols = vec![0u32; self.cols.len()];
        let mut vals = vec![0.0; self.vals.len()];
        for i in 0..self.rows {
            for (c, v) in self.row(i) {
                let k = next[c] as usize;
                cols[k] = i as u32;
                vals[k] = v;
                next[c] += 1;
            }
        }
        Csr { rows: self.cols_count, cols_count: self.rows, offsets: counts, cols, vals }
    }

    /// `A B` (rows sorted; a dense accumulator per row).
    pub fn multiply(&self, b: &Csr) -> Csr {
        let mut offsets = Vec::with_capacity(self.rows + 1);
        offsets.push(0u32);
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        let mut acc = vec![0.0; b.cols_count];
        let mut mark = vec![u32::MAX; b.cols_count];
        let mut touched: Vec<u32> = Vec::new();
        for i in 0..self.rows {
            touched.clear();
            for (k, a) in self.row(i) {
                for (j, v) in b.row(k) {
                    if mark[j] != i as u32 {
                        mark[j] = i as u32;
                        acc[j] = 0.0;
                        touched.push(j as u32);
                    }
                    acc[j] += a * v;
                }
            }
            touched.sort_unstable();
            for &j in &touched {
                cols.push(j);
                vals.push(acc[j as usize]);
            }
            offsets.push(cols.len() as u32);
        }
        Csr { rows: self.rows, cols_count: b.cols_count, offsets, cols, vals }
    }
}

/// `R (A P)` without forming `A P` (a large matrix at fine levels): each row of `A P` is formed when a row of
/// `R` needs it, with the operations of [`Csr::multiply`] in its order, so the result has the same bits as
/// `r.multiply(&a.multiply(p))`. Meant for a `P` with one entry a row (a row of `A P` is formed once per row of `R`
/// that holds it).
pub fn galerkin_product(r: &Csr, a: &Csr, p: &Csr) -> Csr {
    let n = p.cols_count;
    let mut offsets = Vec::with_capacity(r.rows + 1);
    offsets.push(0u32);
    let (mut cols, mut vals) = (Vec::new(), Vec::new());
    // The coarse row's accumulator, and one row of `A P` (stamped per formation: a row of `A P` may be formed for
    // several rows of `R`).
    let (mut acc, mut mark, mut touched) = (vec![0.0; n], vec![u32::MAX; n], Vec::<u32>::new());
    let (mut ap, mut ap_stamp, mut ap_touched) = (vec![0.0; n], vec![usize::MAX; n], Vec::<u32>::new());
    let mut stamp = 0usize;
    for i in 0..r.rows {
        touched.clear();
        for (k, rv) in r.row(i) {
            ap_touched.clear();
            for (m, av) in a.row(k) {
                for (j, pv) in p.row(m) {
                    if ap_stamp[j] != stamp {
                        ap_stamp[j] = stamp;
                        ap[j] = 0.0;
                        ap_touched.push(j as u32);
                    }
                    ap[j] += av * pv;
                }
            }
            stamp += 1;
            ap_touched.sort_unstable();
            for &j in &ap_touched {
                let j = j as usize;
                if mark[j] != i as u32 {
                    mark[j] = i as u32;
                    acc[j] = 0.0;
                    touched.push(j as u32);
                }
                acc[j] += rv * ap[j];
            }
        }
        touched.sort_unstable();
        for &j in &touched {
            cols.push(j);
            vals.push(acc[j as usize]);
        }
        offsets.push(cols.len() as u32);
    }
    Csr { rows: r.rows, cols_count: n, offsets, cols, vals }
}

/// `y = A x` for blocks of `N` values per row (each component a column of right-hand sides), in parallel chunks.
pub fn spmv<const N: usize>(a: &Csr, x: &[[f64; N]], y: &mut [[f64; N]]) {
    crate::parallel::for_each_chunk(y, 1, |first, part| {
        for (k, out) in part.iter_mut().enumerate() {
            let mut s = [0.0; N];
            for (j, v) in a.row(first + k) {
                for c in 0..N {
                    s[c] += v * x[j][c];
                }
            }
            *out = s;
        }
    });
}

/// Sorts one row's `(column, value)` entries and appends them to CSR arrays, duplicates summed (assembly).
pub(crate) fn append_merged_row(row: &mut [(u32, f64)], cols: &mut Vec<u32>, vals: &mut Vec<f64>) {
    row.sort_by_key(|e| e.0);
    let mut k = 0;
    while k < row.len() {
        let c = row[k].0;
        let mut s = 0.0;
        while k < row.len() && row[k].0 == c {
            s += row[k].1;
            k += 1;
        }
        cols.push(c);
        vals.push(s);
    }
}
