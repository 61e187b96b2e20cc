//! The monomial basis of the multivariate power series of Lukes' method (paper eqs. (6)-(12)).
//!
//! A polynomial in `x = (x_1, ..., x_n)` is stored densely over the **graded lexicographic** basis: the
//! monomials `x^a = x_1^a_1 ... x_n^a_n` ordered by total degree `|a|` (0, 1, 2, ...) and, within one
//! degree, by their exponent tuples in descending lexicographic order. For `n = 2`:
//! `1; x1, x2; x1^2, x1 x2, x2^2; x1^3, x1^2 x2, x1 x2^2, x2^3; ...`. The position of a monomial is
//! computed arithmetically (no lookup table), so products and derivatives cost a few integer
//! operations per term.

/// Largest number of states `n`.
pub const MAX_STATES: usize = 6;
/// Largest number of inputs m.
pub const MAX_INPUTS: usize = 3;
/// Largest degree K of the feedback.
pub const MAX_DEGREE: usize = 7;
/// Largest total degree of a term of `f`, `g` or `l`.
pub const MAX_TERM_DEGREE: usize = 16;

/// Exponent tuple of a monomial (entries beyond `n` are 0).
pub type Exponents = [u8; MAX_STATES];

/// The graded lexicographic basis of the polynomials of degree `<= max_degree` in `n` variables.
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    n: usize,
    max_degree: usize,
    /// `count[v][d]`: number of monomials of degree `d` in `v` variables.
    count: Vec<Vec<usize>>,
    /// `offset[d]`: index of the first monomial of degree `d` (`offset[max_degree + 1]` = length).
    offset: Vec<usize>,
    exps: Vec<Exponents>,
}

impl Basis {
    /// The basis for `n` variables (`1..=MAX_STATES`) up to degree `max_degree`.
    pub fn new(n: usize, max_degree: usize) -> Self {
        let n = n.clamp(1, MAX_STATES);
        let mut count = vec![vec![0usize; max_degree + 1]; n + 1];
        count[0][0] = 1;
        for v in 1..=n {
            // Monomials of degree d in v variables: the first exponent a = 0..=d, the rest in v - 1.
            let row: Vec<usize> = (0..=max_degree)
                .map(|d| (0..=d).map(|a| count[v - 1][d - a]).sum())
                .collect();
            count[v] = row;
        }
        let mut offset = Vec::with_capacity(max_degree + 2);
        let mut total = 0;
        for &c in &count[n] {
            offset.push(total);
            total += c;
        }
        offset.push(total);
        let mut exps = Vec::with_capacity(total);
        for d in 0..=max_degree {
            let mut e = [0u8; MAX_STATES];
            push_degree(&mut exps, &mut e, 0, n, d);
        }
        Basis {
            n,
            max_degree,
            count,
            offset,
            exps,
        }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Largest degree.
    pub fn max_degree(&self) -> usize {
        self.max_degree
    }

    /// Number of monomials of degree `<= max_degree`.
    pub fn len(&self) -> usize {
        self.exps.len()
    }

    /// Never true (the constant is always there).
    pub fn is_empty(&self) -> bool {
        self.exps.is_empty()
    }

    /// The index range of the monomials of degree `d` (empty above `max_degree`).
    pub fn degree_range(&self, d: usize) -> std::ops::Range<usize> {
        if d > self.max_degree {
            return self.len()..self.len();
        }
        self.offset[d]..self.offset[d + 1]
    }

    /// The exponents of monomial `i`.
    pub fn exponents(&self, i: usize) -> &Exponents {
        &self.exps[i]
    }

    /// All exponent tuples in basis order.
    pub fn all_exponents(&self) -> &[Exponents] {
        &self.exps
    }

    /// The index of the monomial with exponents `e`, or None if its degree exceeds `max_degree`.
    pub fn index(&self, e: &Exponents) -> Option<usize> {
        let d: usize = e[..self.n].iter().map(|&a| a as usize).sum();
        if d > self.max_degree {
            return None;
        }
        let mut rank = 0;
        let mut rem = d;
        for (i, &ei) in e.iter().enumerate().take(self.n.saturating_sub(1)) {
            let ai = ei as usize;
            // Monomials of the same degree whose exponent i is larger come first.
            let rest = self.n - 1 - i;
            for a in (ai + 1)..=rem {
                rank += self.count[rest][rem - a];
            }
            rem -= ai;
        }
        Some(self.offset[d] + rank)
    }
}

/// Appends the monomials of degree `d` in the variables `i..n` (exponents before `i` fixed in `e`), in
/// descending lexicographic order.
fn push_degree(out: &mut Vec<Exponents>, e: &mut Exponents, i: usize, n: usize, d: usize) {
    if i == n - 1 {
        e[i] = d as u8;
        out.push(*e);
        e[i] = 0;
        return;
    }
    for a in (0..=d).rev() {
        e[i] = a as u8;
        push_degree(out, e, i + 1, n, d - a);
    }
    e[i] = 0;
}

/// Total degree of an exponent tuple.
#[inline]
pub fn degree_of(e: &Exponents) -> usize {
    e.iter().map(|&a| a as usize).sum()
}

/// A dense polynomial over a [`Basis`] (coefficients in basis order; terms above the basis degree are
/// dropped: products are truncated).
pub type Dense = Vec<f64>;

/// `out[degree k] += s * (a * b)[degree k]`: the degree-`k` part of a product, accumulated.
pub fn mul_add_degree(basis: &Basis, a: &[f64], b: &[f64], k: usize, s: f64, out: &mut [f64]) {
    if k > basis.max_degree() {
        return;
    }
    for i in 0..=k {
        let ra = basis.degree_range(i);
        let rb = basis.degree_range(k - i);
        for ia in ra {
            let ca = a[ia];
            if ca == 0.0 {
                continue;
            }
            let ea = basis.exponents(ia);
            for ib in rb.clone() {
                let cb = b[ib];
                if cb == 0.0 {
                    continue;
                }
                let eb = basis.exponents(ib);
                let mut e = [0u8; MAX_STATES];
                for v in 0..MAX_STATES {
                    e[v] = ea[v] + eb[v];
                }
                if let Some(j) = basis.index(&e) {
                    out[j] += s * ca * cb;
                }
            }
        }
    }
}

/// The partial derivative `d a / d x_v` (same basis, the top degree becomes 0).
pub fn derivative(basis: &Basis, a: &[f64], v: usize) -> Dense {
    let mut out = vec![0.0; basis.len()];
    for (i, &c) in a.iter().enumerate() {
        let e = basis.exponents(i);
        if c == 0.0 || e[v] == 0 {
            continue;
        }
        let mut d = *e;
        d[v] -= 1;
        if let Some(j) = basis.index(&d) {
            out[j] += c * e[v] as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_inverts_the_enumeration() {
        for n in 1..=MAX_STATES {
            let b = Basis::new(n, 6);
            for (i, e) in b.all_exponents().iter().enumerate() {
                assert_eq!(b.index(e), Some(i));
            }
        }
    }

    #[test]
    fn order_is_graded_lexicographic() {
        let b = Basis::new(2, 2);
        let got: Vec<[u8; 2]> = b.all_exponents().iter().map(|e| [e[0], e[1]]).collect();
        assert_eq!(got, vec![[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]);
    }
}
