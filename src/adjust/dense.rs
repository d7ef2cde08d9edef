//! Small dense row-major kernels for blocks of size ≤ 9 (and their products).

/// out (p × q) += aᵀ b for row-major a (m × p), b (m × q).
#[inline]
pub fn atb_add(a: &[f64], b: &[f64], m: usize, p: usize, q: usize, out: &mut [f64]) {
    for i in 0..m {
        let ar = &a[i * p..(i + 1) * p];
        let br = &b[i * q..(i + 1) * q];
        for (r, &av) in ar.iter().enumerate() {
            if av == 0.0 {
                continue;
            }
            let o = &mut out[r * q..(r + 1) * q];
            for (ov, &bv) in o.iter_mut().zip(br) {
                *ov += av * bv;
            }
        }
    }
}

/// c (n × m) = a (n × k) · b (k × m).
pub fn matmul(a: &[f64], b: &[f64], n: usize, k: usize, m: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * m];
    for i in 0..n {
        for l in 0..k {
            let av = a[i * k + l];
            if av == 0.0 {
                continue;
            }
            for j in 0..m {
                c[i * m + j] += av * b[l * m + j];
            }
        }
    }
    c
}

/// c (n × m) = aᵀ · b for a (k × n), b (k × m).
pub fn matmul_at(a: &[f64], b: &[f64], k: usize, n: usize, m: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * m];
    atb_add(a, b, k, n, m, &mut c);
    c
}

/// Inverse of a small symmetric positive-definite matrix by Cholesky; None if a pivot
/// is not positive (relative to the matrix's scale).
pub fn spd_inverse(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    if scale <= 0.0 || !scale.is_finite() {
        return None;
    }
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        if d <= 1e-13 * scale {
            return None;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = v / d;
        }
    }
    // inv(L) then inv(A) = inv(L)ᵀ inv(L).
    let mut li = vec![0.0; n * n];
    for j in 0..n {
        li[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let mut v = 0.0;
            for k in j..i {
                v -= l[i * n + k] * li[k * n + j];
            }
            li[i * n + j] = v / l[i * n + i];
        }
    }
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let v: f64 = (i..n).map(|k| li[k * n + i] * li[k * n + j]).sum();
            inv[i * n + j] = v;
            inv[j * n + i] = v;
        }
    }
    Some(inv)
}

/// `v` at length `len`: a buffer too small is replaced by fresh zeroed memory (calloc:
/// pages the parallel writers then fault in themselves, instead of one thread writing
/// hundreds of MB of zeros first); otherwise resized in place, its entries kept (for
/// buffers whose every entry is overwritten).
pub fn resize_fresh(v: &mut Vec<f64>, len: usize) {
    if v.capacity() < len {
        *v = vec![0.0; len];
    } else {
        v.resize(len, 0.0);
    }
}

/// `v` as `len` zeros ([`resize_fresh`] of an emptied buffer).
pub fn zeroed(v: &mut Vec<f64>, len: usize) {
    v.clear();
    resize_fresh(v, len);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd_inverse_inverts_and_refuses_singular() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let inv = spd_inverse(&a, 3).unwrap();
        let p = matmul(&a, &inv, 3, 3, 3);
        for i in 0..3 {
            for j in 0..3 {
                assert!((p[i * 3 + j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let sing = [1.0, 2.0, 2.0, 4.0];
        assert!(spd_inverse(&sing, 2).is_none());
    }
}
