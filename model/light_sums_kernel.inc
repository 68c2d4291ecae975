// The light-sum kernel over blocks of eight lights, written once and compiled per instruction
// set. Included inside an anonymous namespace of a translation unit
// (model/shading_light_sums*.cpp) after that unit defined its backend: kStepLanes, the lights
// of one step (8, one block, or 16, two blocks), the lane types VF (kStepLanes floats) and VM
// (kStepLanes-lane mask), VA (the eight-lane accumulator) and
//   vset1 vload vzero   + - * /   vfma(a, b, c) = a b + c   vfnma(a, b, c) = c - a b
//   vsqrt vmax0 (max(x, 0), NaN -> 0) vmin   vgt vlt   VM & |   vsel(m, a, b) vmask(m, a)
//   vbits (lane bit mask) vfirst(n) (lanes < n) vall vnone
//   vacc_zero, vaccumulate(acc, a, b) (acc + a b per lane, the step's blocks in order, so light
//   k is always added in lane k mod 8 in increasing k), vhsum(acc) (fixed order)
//   vvisibility_bits(rows, candidates, bary), vvisibility_bytes(bits, bary) (the interpolated
//   visibility-cache bits, from the cache rows or from the step's lights' bits per vertex)
//   vcandidate_bits(row, candidates) (the step's lights' cache bits of one row, lane j -> bit j)
// Nothing else may be called from here (see model/light_sums_kernel.h on why). Every operation
// is correctly rounded and applied lane by lane in the same order whatever kStepLanes, so a
// backend with FMA gives the same bits at 8 or 16 lanes a step.
//
// The math is shade_light_sums of model/shading_model.h with the GGX / Smith / Fresnel pieces
// regrouped so a light costs one divide and two square roots. With h = wi + wo unnormalised,
// |h|^2 = len2 and n . h = ci + co = q, the scalar kernels' 1 - (n . h / |h|)^2 is
// (len2 - q^2) / len2 = (|h x n|^2 + len2 (1 - |n|^2)) / len2 = tang2 / len2, free of the
// cancellation of len2 - q^2 near the lobe's peak (where it is ~alpha^2 and alpha^2 may be 1e-6;
// the 1 - |n|^2 term, ~1e-7 for a float unit vector, matters there too, and is taken as
// q^2 (1 - |n|^2): the same there, where len2 ~ q^2, and negligible elsewhere):
//   D   = alpha^2 / (pi t^2),  t = (tang2 + alpha^2 q^2) / len2 = tD / len2
//   Vis = 1 / (2 X),           X = co Si + ci So,  Si = sqrt(alpha^2 + (1 - alpha^2) ci^2)
//   F   = (rs^2 + rp^2) / 2 = Fn / (2 Fd), rs = (c - eta ct) / (c + eta ct),
//         rp = (eta c - ct) / (eta c + ct), c = wi . h / |h| = |h| / 2, ct = sqrt(1 - sin2_t);
//         with s2 = 1 - c^2 = 1 - len2 / 4, sin2_t = s2 / eta^2 and u = c ct =
//         sqrt((1 - s2)(1 - sin2_t)), the products need u only (one root, not two), and the
//         numerator not even u:
//         rs_n rp_d = P + Q, rp_n rs_d = P - Q, so Fn = (P + Q)^2 + (P - Q)^2 = 2 (P^2 + Q^2),
//         rs_d rp_d = 2 eta - (eta + 1 / eta) s2 + (1 + eta^2) u,
//         P = (1 / eta - eta) s2 = eta (c^2 - ct^2), Q^2 = (1 - eta^2)^2 u^2
//   s f ci = s alpha^2 / (2 pi) * ci len2^2 (Fn / 2) / ((tD rs_d rp_d)^2 X)   (Fd = (rs_d rp_d)^2;
//            F = 1: Fn / 2 = 1, rs_d rp_d = 1 under TIR), the first factor applied to the sum

static inline void light_sums_kernel(const LightSumParams& p, const LightArrays& L,
                                     const VisibilitySource& vis, LightSumOut* out) {
    const VF zero = vzero(), one = vset1(1.0f), quarter = vset1(0.25f);
    const VF nx = vset1(p.n[0]), ny = vset1(p.n[1]), nz = vset1(p.n[2]);
    const VF wox = vset1(p.wo[0]), woy = vset1(p.wo[1]), woz = vset1(p.wo[2]);
    const VF co = vset1(p.cos_o), a2 = vset1(p.alpha2), one_m_a2 = vset1(1.0f - p.alpha2);
    const VF a2_nd = vset1(p.alpha2 + p.n_defect);
    const VF So = vset1(p.smith_o);
    const VF inv_eta2 = vset1(1.0f / (p.eta * p.eta));
    // The Fresnel products in c^2 = 1 - s2, ct^2 = 1 - s2 / eta^2 and u = c ct (see above).
    const float fr_p = 1.0f / p.eta - p.eta, fr_q = 1.0f - p.eta * p.eta;
    const VF fr_p2 = vset1(fr_p * fr_p), fr_q2 = vset1(fr_q * fr_q);
    const VF fr_r = vset1(p.eta + 1.0f / p.eta), fr_s = vset1(1.0f + p.eta * p.eta);
    const VF two_eta = vset1(2.0f * p.eta);
    const VF w0 = vset1(p.width[0]), w1 = vset1(p.width[1]), w2 = vset1(p.width[2]);
    const VF neg_max_width = vset1(-p.max_width);  // ci + w > 0 is ci > -w, rounding included
    const VM surface_on = p.surface ? vall() : vnone();
    const VM subsurface_on = p.subsurface ? vall() : vnone();

    // Everything the loop reads is copied into locals first: the compiler cannot tell that the
    // stores of horizon_out leave p, L and vis alone, and would reload them every step.
    const int K = L.K;
    const float *const Ldx = L.dx, *const Ldy = L.dy, *const Ldz = L.dz;
    const float *const L0 = L.L[0], *const L1 = L.L[1], *const L2 = L.L[2];
    const int32_t* const candidate = L.candidate;
    const bool surface = p.surface != 0, subsurface = p.subsurface != 0, cull = p.cull != 0;
    const float* const dense = vis.dense;
    const uint8_t *const bits0 = vis.light_bits[0], *const bits1 = vis.light_bits[1],
                         *const bits2 = vis.light_bits[2];
    const uint64_t* const rows[3] = {vis.rows[0], vis.rows[1], vis.rows[2]};
    const float bary[3] = {vis.bary[0], vis.bary[1], vis.bary[2]};

    int contributing = 0, below = 0, occluded = 0, lanes = 0;
    if (p.horizon_out) {
        int32_t* const listed = p.horizon_out;
        for (int base = 0; base < K; base += kStepLanes) {
            const int n = K - base < kStepLanes ? K - base : kStepLanes;
            const VF ci =
                vfma(nz, vload(Ldz + base), vfma(ny, vload(Ldy + base), nx * vload(Ldx + base)));
            const int hbits = vbits(vfirst(n) & ((surface_on & vgt(ci, zero)) |
                                                 (subsurface_on & vgt(ci, neg_max_width))));
            for (int j = 0; j < n; ++j)
                if (hbits & (1 << j)) listed[contributing++] = base + j;
        }
        out->contributing = contributing;
        out->below_horizon = out->occluded = out->lanes = 0;
        for (int ch = 0; ch < 3; ++ch) out->surface[ch] = out->subsurface[ch] = 0.0f;
        return;
    }

    VA S0 = vacc_zero(), S1 = vacc_zero(), S2 = vacc_zero();
    VA D0 = vacc_zero(), D1 = vacc_zero(), D2 = vacc_zero();
    for (int base = 0; base < K; base += kStepLanes) {
        const int n = K - base < kStepLanes ? K - base : kStepLanes;
        const VM valid = vfirst(n);
        const VF dx = vload(Ldx + base), dy = vload(Ldy + base), dz = vload(Ldz + base);
        const VF ci = vfma(nz, dz, vfma(ny, dy, nx * dx));
        // Horizon culling (light_is_culled): no surface term below n . wi = 0, no subsurface
        // term below n . wi = -max_c sigma_c.
        const VM up = vgt(ci, zero);
        const VM horizon = valid & ((surface_on & up) | (subsurface_on & vgt(ci, neg_max_width)));
        const int hbits = vbits(horizon);
        if (cull && hbits == 0) {
            below += n;
            continue;
        }
        VF V;
        if (dense) {
            if (n == kStepLanes) {
                V = vload(dense + base);
            } else {
                float tail[kStepLanes] = {};
                for (int j = 0; j < n; ++j) tail[j] = dense[base + j];
                V = vload(tail);
            }
        } else if (bits0) {
            unsigned bits[3] = {0, 0, 0};  // the step's bytes, block j / 8 at bit j
            for (int j = 0; j < n; j += kLightLanes) {
                bits[0] |= unsigned(bits0[(base + j) / kLightLanes]) << j;
                bits[1] |= unsigned(bits1[(base + j) / kLightLanes]) << j;
                bits[2] |= unsigned(bits2[(base + j) / kLightLanes]) << j;
            }
            V = vvisibility_bytes(bits, bary);
        } else if (rows[0]) {
            V = vvisibility_bits(rows, candidate + base, bary);
        } else {
            V = one;
        }
        const VM live = horizon & vgt(V, zero);
        const int lbits = vbits(live);
        const int nh = __builtin_popcount(unsigned(hbits)),
                  nl = __builtin_popcount(unsigned(lbits));
        below += n - nh;
        occluded += nh - nl;
        contributing += nl;
        if (cull && lbits == 0) continue;
        lanes += (n + kLightLanes - 1) / kLightLanes * kLightLanes;  // the step's blocks
        // V (L Omega)_c, exactly 0 on culled lanes (whatever the padding holds).
        const VF Vl = vmask(live, V);
        const VF VL0 = Vl * vload(L0 + base), VL1 = Vl * vload(L1 + base),
                 VL2 = Vl * vload(L2 + base);
        if (surface) {
            const VF hx = dx + wox, hy = dy + woy, hz = dz + woz;
            const VF len2 = vfma(hz, hz, vfma(hy, hy, hx * hx));
            const VF q = ci + co;
            const VF tx = vfnma(hz, ny, hy * nz), ty = vfnma(hx, nz, hz * nx),
                     tz = vfnma(hy, nx, hx * ny);
            // tang2 + alpha^2 q^2 with the |n| term taken at q^2 instead of len2: they differ by
            // |h x n|^2 (1 - |n|^2), a relative 1e-7 of tang2, and it saves a multiply.
            const VF tD = vfma(a2_nd, q * q, vfma(tz, tz, vfma(ty, ty, tx * tx)));
            // Exact dielectric Fresnel at wi . h from c^2 = len2 / 4 (exact), one root.
            const VF s2 = vmax0(vfnma(len2, quarter, one));  // 1 - c^2
            const VF ct2 = vfnma(s2, inv_eta2, one);         // 1 - sin2_t; <= 0: TIR
            const VM refracts = vgt(ct2, zero);
            // (c ct)^2; its root is NaN under TIR, where the selects below drop it.
            const VF u2 = (one - s2) * ct2;
            const VF Fd_sqrt = vfma(fr_s, vsqrt(u2), vfnma(s2, fr_r, two_eta));
            const VF Fn_half = vsel(refracts, vfma(fr_p2 * s2, s2, fr_q2 * u2), one);
            const VF Fd_root = vsel(refracts, Fd_sqrt, one);
            // Height-correlated Smith: X = co Si + ci So.
            const VF Si = vsqrt(vfma(one_m_a2, ci * ci, a2));
            const VF X = vfma(co, Si, ci * So);
            const VF num = ci * (len2 * len2) * Fn_half;
            const VF tF = tD * Fd_root;
            const VF den = (tF * tF) * X;
            const VF spec = vmask(live & up, num / den);
            S0 = vaccumulate(S0, VL0, spec);
            S1 = vaccumulate(S1, VL1, spec);
            S2 = vaccumulate(S2, VL2, spec);
        }
        if (subsurface) {
            D0 = vaccumulate(D0, VL0, vmax0(ci + w0));
            D1 = vaccumulate(D1, VL1, vmax0(ci + w1));
            D2 = vaccumulate(D2, VL2, vmax0(ci + w2));
        }
    }
    // The per-sample factors of every light's term, s alpha^2 / (2 pi) (with Fn halved) and
    // 1 / N(width_c), are applied to the sums once rather than to each lane: three multiplies
    // fewer per subsurface lane and one per surface lane, on the two pipes that bound the loop.
    const float spec_k = p.specular * p.alpha2 * 0.15915494309189535f;  // s alpha^2 / (2 pi)
    out->surface[0] = vhsum(S0) * spec_k, out->surface[1] = vhsum(S1) * spec_k,
    out->surface[2] = vhsum(S2) * spec_k;
    out->subsurface[0] = vhsum(D0) * p.inv_norm[0], out->subsurface[1] = vhsum(D1) * p.inv_norm[1],
    out->subsurface[2] = vhsum(D2) * p.inv_norm[2];
    out->contributing = contributing;
    out->below_horizon = below;
    out->occluded = occluded;
    out->lanes = lanes;
}

static inline void light_bits_kernel(const LightArrays& L, const uint64_t* row, uint8_t* out) {
    for (int base = 0; base < L.K; base += kStepLanes) {
        const int n = L.K - base < kStepLanes ? L.K - base : kStepLanes;
        const unsigned bits = vcandidate_bits(row, L.candidate + base);
        for (int j = 0; j < n; j += kLightLanes) {
            const int m = n - j < kLightLanes ? n - j : kLightLanes;
            out[(base + j) / kLightLanes] = uint8_t((bits >> j) & ((1u << m) - 1));
        }
    }
}
