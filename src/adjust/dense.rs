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

/// Inverse of a small symmetric positive-definite matrix by Cholesky into `inv` (n × n,
/// every entry written on success), its scratch on the stack up to n = 9; false if a pivot
/// is not positive (relative to the matrix's scale) or `inv` is not n × n.
pub fn spd_inverse_into(a: &[f64], n: usize, inv: &mut [f64]) -> bool {
    if a.len() < n * n || inv.len() != n * n {
        return false;
    }
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    if scale <= 0.0 || !scale.is_finite() {
        return false;
    }
    let (mut l_stack, mut li_stack) = ([0.0f64; 81], [0.0f64; 81]);
    let (mut l_heap, mut li_heap) = (Vec::new(), Vec::new());
    let (l, li): (&mut [f64], &mut [f64]) = if n * n <= 81 {
        (&mut l_stack[..n * n], &mut li_stack[..n * n])
    } else {
        l_heap.resize(n * n, 0.0);
        li_heap.resize(n * n, 0.0);
        (&mut l_heap, &mut li_heap)
    };
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        if d <= 1e-13 * scale {
            return false;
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
    for i in 0..n {
        for j in 0..=i {
            let v: f64 = (i..n).map(|k| li[k * n + i] * li[k * n + j]).sum();
            inv[i * n + j] = v;
            inv[j * n + i] = v;
        }
    }
    true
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

/// Lets go of a large value (hundreds of MB: the Jacobians, the selected inverse) on a
/// thread of its own, so that giving its pages back to the system (unmapping them takes
/// ≈ 0.1 s at 10,000 images) overlaps the work that follows. Should no thread be
/// available, the closure, and the value with it, is dropped where it failed to start.
pub(crate) fn drop_in_background<T: Send + 'static>(value: T) {
    let started = std::thread::Builder::new()
        .name("syncal-free".into())
        .spawn(move || drop(value));
    drop(started);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd_inverse_inverts_and_refuses_singular() {
        // 3 × 3 (scratch on the stack) and 10 × 10 (on the heap).
        let a3 = vec![4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let a10: Vec<f64> = (0..100usize)
            .map(|e| {
                let (i, j) = (e / 10, e % 10);
                if i == j {
                    12.0 + i as f64
                } else {
                    1.0 / (1.0 + i.abs_diff(j) as f64)
                }
            })
            .collect();
        for (a, n) in [(a3, 3), (a10, 10)] {
            let mut inv = vec![f64::NAN; n * n];
            assert!(spd_inverse_into(&a, n, &mut inv));
            let p = matmul(&a, &inv, n, n, n);
            for i in 0..n {
                for j in 0..n {
                    assert!((p[i * n + j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
                }
            }
            assert!(!spd_inverse_into(&a, n, &mut inv[1..]), "wrong output size");
        }
        let sing = [1.0, 2.0, 2.0, 4.0];
        assert!(!spd_inverse_into(&sing, 2, &mut [0.0; 4]));
    }
}
