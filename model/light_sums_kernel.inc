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
// regrouped so a light costs one divide and three square roots. With h = wi + wo unnormalised,
// |h|^2 = len2 and n . h = ci + co = q, the scalar kernels' 1 - (n . h / |h|)^2 is
// (len2 - q^2) / len2 = (|h x n|^2 + len2 (1 - |n|^2)) / len2 = tang2 / len2, free of the
// cancellation of len2 - q^2 near the lobe's peak (where it is ~alpha^2 and alpha^2 may be 1e-6;
// the 1 - |n|^2 term, ~1e-7 for a float unit vector, matters there too):
//   D   = alpha^2 / (pi t^2),  t = (tang2 + alpha^2 q^2) / len2 = tD / len2
//   Vis = 1 / (2 X),           X = co Si + ci So,  Si = sqrt(alpha^2 + (1 - alpha^2) ci^2)
//   F   = (rs^2 + rp^2) / 2 = Fn / (2 Fd), rs = (c - eta ct) / (c + eta ct),
//         rp = (eta c - ct) / (eta c + ct), c = wi . h / |h| = |h| / 2, ct = sqrt(1 - sin2_t)
//   s f ci = s alpha^2 / (4 pi) * ci len2^2 Fn / (tD^2 X Fd)      (F = 1, Fn / Fd = 2, under TIR)

static inline void light_sums_kernel(const LightSumParams& p, const LightArrays& L,
                                     const VisibilitySource& vis, LightSumOut* out) {
    const VF zero = vzero(), one = vset1(1.0f), half = vset1(0.5f), two = vset1(2.0f);
    const VF nx = vset1(p.n[0]), ny = vset1(p.n[1]), nz = vset1(p.n[2]);
    const VF n_defect = vset1(p.n_defect);
    const VF wox = vset1(p.wo[0]), woy = vset1(p.wo[1]), woz = vset1(p.wo[2]);
    const VF co = vset1(p.cos_o), a2 = vset1(p.alpha2), one_m_a2 = vset1(1.0f - p.alpha2);
    const VF So = vset1(p.smith_o);
    const VF eta = vset1(p.eta), inv_eta2 = vset1(1.0f / (p.eta * p.eta));
    const VF spec_k = vset1(p.specular * p.alpha2 * 0.07957747154594767f);  // s alpha^2 / (4 pi)
    const VF w[3] = {vset1(p.width[0]), vset1(p.width[1]), vset1(p.width[2])};
    const VF inv_norm[3] = {vset1(p.inv_norm[0]), vset1(p.inv_norm[1]), vset1(p.inv_norm[2])};
    const VF max_width = vset1(p.max_width);
    const VM surface_on = p.surface ? vall() : vnone();
    const VM subsurface_on = p.subsurface ? vall() : vnone();

    VA S[3] = {vacc_zero(), vacc_zero(), vacc_zero()},
       D[3] = {vacc_zero(), vacc_zero(), vacc_zero()};
    int contributing = 0, below = 0, occluded = 0, lanes = 0;
    for (int base = 0; base < L.K; base += kStepLanes) {
        const int n = L.K - base < kStepLanes ? L.K - base : kStepLanes;
        const VM valid = vfirst(n);
        const VF dx = vload(L.dx + base), dy = vload(L.dy + base), dz = vload(L.dz + base);
        const VF ci = vfma(nz, dz, vfma(ny, dy, nx * dx));
        // Horizon culling (light_is_culled): no surface term below n . wi = 0, no subsurface
        // term below n . wi = -max_c sigma_c.
        const VM up = vgt(ci, zero);
        const VM horizon =
            valid & ((surface_on & up) | (subsurface_on & vgt(ci + max_width, zero)));
        const int hbits = vbits(horizon);
        if (p.horizon_out) {
            for (int j = 0; j < n; ++j)
                if (hbits & (1 << j)) p.horizon_out[contributing++] = base + j;
            continue;
        }
        if (p.cull && hbits == 0) {
            below += n;
            continue;
        }
        VF V;
        if (vis.dense) {
            if (n == kStepLanes) {
                V = vload(vis.dense + base);
            } else {
                float tail[kStepLanes] = {};
                for (int j = 0; j < n; ++j) tail[j] = vis.dense[base + j];
                V = vload(tail);
            }
        } else if (vis.light_bits[0]) {
            unsigned bits[3] = {0, 0, 0};  // the step's bytes, block j / 8 at bit j
            for (int j = 0; j < n; j += kLightLanes)
                for (int v = 0; v < 3; ++v)
                    bits[v] |= unsigned(vis.light_bits[v][(base + j) / kLightLanes]) << j;
            V = vvisibility_bytes(bits, vis.bary);
        } else if (vis.rows[0]) {
            V = vvisibility_bits(vis.rows, L.candidate + base, vis.bary);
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
        if (p.cull && lbits == 0) continue;
        lanes += (n + kLightLanes - 1) / kLightLanes * kLightLanes;  // the step's blocks
        // V (L Omega)_c, exactly 0 on culled lanes (whatever the padding holds).
        const VF Vl = vmask(live, V);
        const VF VL[3] = {Vl * vload(L.L[0] + base), Vl * vload(L.L[1] + base),
                          Vl * vload(L.L[2] + base)};
        if (p.surface) {
            const VF hx = dx + wox, hy = dy + woy, hz = dz + woz;
            const VF len2 = vfma(hz, hz, vfma(hy, hy, hx * hx));
            const VF q = ci + co;
            const VF tx = vfnma(hz, ny, hy * nz), ty = vfnma(hx, nz, hz * nx),
                     tz = vfnma(hy, nx, hx * ny);
            const VF tang2 = vfma(len2, n_defect, vfma(tz, tz, vfma(ty, ty, tx * tx)));
            const VF tD = vfma(a2, q * q, tang2);
            // Exact dielectric Fresnel at wi . h.
            const VF c = vmin(vsqrt(len2) * half, one);
            const VF sin2_t = vfnma(c, c, one) * inv_eta2;
            const VM refracts = vlt(sin2_t, one);
            const VF ct = vsqrt(vmax0(one - sin2_t));
            const VF rs_n = vfnma(eta, ct, c), rs_d = vfma(eta, ct, c);
            const VF rp_n = vfnma(one, ct, eta * c), rp_d = vfma(eta, c, ct);
            const VF A = rs_n * rp_d, B = rp_n * rs_d, Fd_sqrt = rs_d * rp_d;
            const VF Fn = vsel(refracts, vfma(A, A, B * B), two);
            const VF Fd = vsel(refracts, Fd_sqrt * Fd_sqrt, one);
            // Height-correlated Smith: X = co Si + ci So.
            const VF Si = vsqrt(vfma(one_m_a2, ci * ci, a2));
            const VF X = vfma(co, Si, ci * So);
            const VF num = spec_k * ci * (len2 * len2) * Fn;
            const VF den = (tD * tD) * X * Fd;
            const VF spec = vmask(live & up, num / den);
            for (int ch = 0; ch < 3; ++ch) S[ch] = vaccumulate(S[ch], VL[ch], spec);
        }
        if (p.subsurface)
            for (int ch = 0; ch < 3; ++ch)
                D[ch] = vaccumulate(D[ch], VL[ch], vmax0(ci + w[ch]) * inv_norm[ch]);
    }
    for (int ch = 0; ch < 3; ++ch) {
        out->surface[ch] = vhsum(S[ch]);
        out->subsurface[ch] = vhsum(D[ch]);
    }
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
