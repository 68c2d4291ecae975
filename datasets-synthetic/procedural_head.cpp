#include "datasets-synthetic/procedural_head.h"

#include "datasets-synthetic/skin_tones.h"

#include "core/error.h"
#include "datasets-synthetic/noise.h"
#include "datasets-synthetic/sdf.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <memory>
#include <vector>

namespace lsf::data {
namespace {

using sdf::smax;
using sdf::smin;
using sdf::smoothstep;
using sdf::ssub;

struct EarGeometry {
    Vec3f centre;
    Mat3f frame;   // columns: outward normal, up, forward (ear-local axes)
    Vec3f disc_r;  // along (normal, up, forward)
    float rim_a, rim_b, rim_r, rim_offset;
    Vec3f lobe_c, lobe_r;  // ear-local
    // Root: a rounded slab from the ear's front-lower edge (helix root down to the lobe)
    // straight into the head, the line along which a real ear is attached.
    Vec3f root_o, root_e1, root_e2;
    float root_r;
    Vec3f flap;  // a point in the free part of the disc (upper back), mid-thickness
};

// All primitives of one head, design frame (meters). Built once per shape.
struct HeadGeometry {
    Vec3f cranium_c, cranium_r, parietal_c, parietal_r, occiput_c, occiput_r, midface_c, midface_r,
        jaw_c, jaw_r;
    Vec3f gonion_c[2];
    float gonion_r;
    Vec3f chin_c, chin_r, muzzle_c, muzzle_r;
    Vec3f brow_a[2], brow_b[2];
    float brow_r;
    Vec3f socket_c[2], socket_r, eye_c[2];
    float eye_r, lid_upper, lid_lower;  // eyelid edges (heights of the cutting planes)
    Vec3f cheek_c[2], cheek_r;
    Vec3f nasion, tip;
    float bridge_ra, bridge_rb, nose_xscale;
    Vec3f bulb_c;
    float bulb_r;
    Vec3f ala_c[2], ala_r, nostril_c[2], nostril_r;
    Vec3f lip_up_c, lip_up_r, lip_lo_c, lip_lo_r, crease_c, crease_r;
    EarGeometry ear[2];
    float ear_bound;  // radius of a sphere about each ear's centre containing it
    Vec3f neck_axis;
    float neck_r, neck_y0, neck_y1, neck_round;
    Eigen::AlignedBox3f bounds;  // conservative box around the whole head
};

float ear_sdf(const EarGeometry& e, const Vec3f& p, bool with_root = true);
struct HeadParts {
    float total;
    float without_ears;
    float lips;
    float ears;
    float eyes;
};
HeadParts head_parts(const HeadGeometry& g, const Vec3f& p, bool with_ears = true);

// Half-width of an ellipsoid at (y, z), 0 outside its silhouette.
float half_width(const Vec3f& c, const Vec3f& r, float y, float z) {
    const float a = (y - c.y()) / r.y(), b = (z - c.z()) / r.z();
    return r.x() * std::sqrt(std::max(0.0f, 1.0f - a * a - b * b));
}

HeadGeometry build_geometry(const HeadShape& s) {
    HeadGeometry g;
    g.cranium_c = Vec3f(0.0f, 0.043f, -0.012f);
    g.cranium_r = Vec3f(0.076f * s.width, 0.085f * s.crown, 0.098f * s.length);
    g.parietal_c = Vec3f(0.0f, 0.062f, -0.022f);
    g.parietal_r = Vec3f(0.073f * s.width, 0.066f * s.crown, 0.084f * s.length);
    g.occiput_c = Vec3f(0.0f, 0.015f, -0.045f * s.length);
    g.occiput_r = Vec3f(0.066f * s.width, 0.072f, 0.070f * s.length);
    g.midface_c = Vec3f(0.0f, -0.012f, 0.030f);
    g.midface_r = Vec3f(0.060f * (0.5f + 0.5f * s.width), 0.058f, 0.066f);
    g.jaw_c = Vec3f(0.0f, -0.048f - 0.004f * (s.jaw_drop - 1.0f), 0.022f);
    g.jaw_r = Vec3f(0.054f * s.jaw_width, 0.044f * s.jaw_drop, 0.064f);
    for (int k = 0; k < 2; ++k) {
        const float side = k == 0 ? 1.0f : -1.0f;
        g.gonion_c[k] = Vec3f(side * 0.046f * s.jaw_width, -0.050f * s.jaw_drop, -0.014f);
    }
    g.gonion_r = 0.016f;
    g.chin_c = Vec3f(0.0f, -0.080f * s.jaw_drop, 0.066f + 0.006f * (s.chin - 1.0f));
    g.chin_r = Vec3f(0.017f, 0.013f, 0.014f) * (0.85f + 0.15f * s.chin);
    g.muzzle_c = Vec3f(0.0f, -0.040f, 0.058f);
    g.muzzle_r = Vec3f(0.032f * s.mouth_width, 0.030f, 0.034f);

    const float eye_x = 0.032f * s.eye_spacing, eye_y = 0.016f;
    for (int k = 0; k < 2; ++k) {
        const float side = k == 0 ? 1.0f : -1.0f;
        g.brow_a[k] = Vec3f(side * 0.046f * s.eye_spacing, 0.027f, 0.071f);
        g.brow_b[k] = Vec3f(side * 0.008f, 0.033f, 0.087f);
        g.socket_c[k] = Vec3f(side * eye_x, eye_y + 0.001f, 0.086f);
        g.eye_c[k] = Vec3f(side * eye_x, eye_y, 0.068f - 0.003f * (s.socket_depth - 1.0f));
        g.cheek_c[k] = Vec3f(side * 0.041f * s.width, -0.002f, 0.058f);
    }
    g.brow_r = 0.008f * s.brow;
    g.socket_r = Vec3f(0.018f, 0.013f, 0.013f * s.socket_depth);
    g.eye_r = 0.0120f;
    g.lid_upper = eye_y + 0.0030f;
    g.lid_lower = eye_y - 0.0050f;
    g.cheek_r = Vec3f(0.021f, 0.014f, 0.020f) * (0.8f + 0.2f * s.cheek);

    g.nasion = Vec3f(0.0f, 0.024f, 0.086f);
    g.tip = g.nasion + Vec3f(0.0f, -0.038f * s.nose_length, 0.022f * s.nose_projection);
    g.bridge_ra = 0.0055f;
    g.bridge_rb = 0.0085f;
    g.nose_xscale = 0.75f * s.nose_width;
    g.bulb_c = g.tip + Vec3f(0.0f, -0.002f, -0.002f);
    g.bulb_r = 0.0085f * (0.8f + 0.2f * s.nose_width);
    for (int k = 0; k < 2; ++k) {
        const float side = k == 0 ? 1.0f : -1.0f;
        g.ala_c[k] = Vec3f(side * 0.0120f * s.nose_width, g.tip.y() - 0.004f, g.tip.z() - 0.016f);
        g.nostril_c[k] =
            Vec3f(side * 0.0065f * s.nose_width, g.tip.y() - 0.0085f, g.tip.z() - 0.008f);
    }
    g.ala_r = Vec3f(0.0075f, 0.0060f, 0.0080f);
    g.nostril_r = Vec3f(0.0035f, 0.0025f, 0.005f);

    const float mouth_y = -0.048f;
    const float lf = s.lip_fullness, mw = s.mouth_width;
    // Lips stand out of the muzzle (front at z = 0.092) by 2-6 mm whatever their fullness.
    g.lip_up_r = Vec3f(0.023f * mw, 0.0055f * lf, 0.0075f * lf);
    g.lip_up_c = Vec3f(0.0f, mouth_y + 0.0050f, 0.0935f + 0.0030f * lf - g.lip_up_r.z());
    g.lip_lo_r = Vec3f(0.020f * mw, 0.0060f * lf, 0.0075f * lf);
    g.lip_lo_c = Vec3f(0.0f, mouth_y - 0.0060f, 0.0915f + 0.0030f * lf - g.lip_lo_r.z());
    g.crease_c = Vec3f(0.0f, mouth_y, 0.0940f + 0.003f * lf);
    g.crease_r = Vec3f(0.022f * mw, 0.0009f, 0.008f);

    g.neck_axis = Vec3f(0.0f, 0.0f, -0.012f);
    g.neck_r = 0.054f * s.neck;
    g.neck_y0 = -0.140f;
    g.neck_y1 = -0.030f;
    g.neck_round = 0.012f;

    // Ears: a thin disc (4.4 mm) with a helix rim and a lobe, in the plane tangent to the
    // cranium at the ear point, pushed out along the cranium's normal (4.5 mm at its front
    // edge, more if the clearance check below asks), flared back by ear_flare_deg about the
    // disc's front edge and tilted back by ear_tilt_deg. The flap joins the head only along
    // its root.
    const float ear_y = 0.004f, ear_z = -0.012f * s.length;
    const float side_x = half_width(g.cranium_c, g.cranium_r, ear_y, ear_z);
    const float phi = s.ear_flare_deg * kDegToRad, tau = s.ear_tilt_deg * kDegToRad;
    const Vec3f side_point(side_x, ear_y, ear_z);  // right side; the left one mirrors it
    const Vec3f n0 = (side_point - g.cranium_c)
                         .cwiseQuotient(g.cranium_r.cwiseProduct(g.cranium_r))
                         .normalized();
    const Vec3f fwd0 = (Vec3f::UnitZ() - n0 * n0.z()).normalized();
    const Vec3f up0 = fwd0.cross(n0);
    const Vec3f n = std::cos(phi) * n0 + std::sin(phi) * fwd0;
    const Vec3f fwd_flared = -std::sin(phi) * n0 + std::cos(phi) * fwd0;
    const Vec3f up = std::cos(tau) * up0 - std::sin(tau) * fwd_flared;
    const Vec3f fwd = std::sin(tau) * up0 + std::cos(tau) * fwd_flared;
    const Vec3f disc_r(0.0022f, 0.029f * s.ear_size, 0.017f * s.ear_size);
    const float rim_a = 0.027f * s.ear_size, rim_b = 0.0150f * s.ear_size, rim_r = 0.0026f;
    const float extent_up = std::max(disc_r.y(), rim_a + rim_r);
    const float extent_fwd = std::max(disc_r.z(), rim_b + rim_r);
    // The disc point nearest the tangent plane is sin(phi) |(a sin tau, b cos tau)| inward of
    // the centre.
    constexpr float kFrontGap = 0.0045f;
    float offset = kFrontGap + std::sin(phi) * sdf::length2(extent_up * std::sin(tau),
                                                            extent_fwd * std::cos(tau));
    const Mat3f mirror = Vec3f(-1.0f, 1.0f, 1.0f).asDiagonal();
    auto place_ears = [&](float out) {
        for (int k = 0; k < 2; ++k) {
            const Mat3f m = k == 0 ? Mat3f::Identity() : mirror;
            EarGeometry& e = g.ear[k];
            e.frame.col(0) = m * n;
            e.frame.col(1) = m * up;
            e.frame.col(2) = m * fwd;
            e.centre = m * (side_point + out * n0);
            e.disc_r = disc_r;
            e.rim_a = rim_a;
            e.rim_b = rim_b;
            e.rim_r = rim_r;
            e.rim_offset = 0.0010f;
            e.lobe_c = Vec3f(0.0f, -0.022f * s.ear_size, -0.002f);
            e.lobe_r = Vec3f(0.0030f, 0.0095f, 0.0090f) * s.ear_size;
            // Along the front edge: from above the centre down to the bottom of the lobe
            // (an attached lobe).
            e.root_o = e.centre + e.frame * Vec3f(0.0f, 0.006f, 0.6f * disc_r.z());
            const Vec3f lobe_front =
                e.centre + e.frame * (e.lobe_c + Vec3f(0.0f, -0.7f * e.lobe_r.y(), 0.002f));
            e.root_e1 = lobe_front - e.root_o;
            // Straight into the head along the cranium's normal (orthogonal to the edge), to
            // 8 mm below the tangent plane: a short path entering the head once.
            Vec3f inward = -(m * n0);
            inward -= e.root_e1.normalized() * inward.dot(e.root_e1.normalized());
            e.root_e2 = inward.normalized() * (out + 0.008f);
            e.root_r = 0.0030f;
            e.flap = e.centre + e.frame.col(1) * (0.35f * disc_r.y()) -
                     e.frame.col(2) * (0.45f * disc_r.z());
        }
    };
    place_ears(offset);

    // Clearance: the cranium is not the whole head (jaw, neck and blends bulge below the ear),
    // so push the ear out until its disc, rim and lobe are kClearance from the rest of the
    // head except next to the root. The flap then touches the head only along its root (a
    // convex slab) and the attached lobe next to it: one contact strip, no tunnel. (Checked
    // for genus 0 on seeds 0-15 and in the tests; a tunnel would need a second contact.)
    {
        constexpr float kClearance = 0.0035f;  // > the ear-head blend radius (2.5 mm)
        constexpr float kRootZone = 0.008f;    // within this of the root the ear may touch
        std::vector<Vec3f> local;              // ear-local (n, up, fwd) points inside the ear
        const EarGeometry& e = g.ear[0];
        for (float qn = -0.0045f; qn <= 0.0046f; qn += 0.0015f)
            for (float qu = -0.034f * s.ear_size; qu <= extent_up; qu += 0.002f)
                for (float qf = -extent_fwd; qf <= extent_fwd; qf += 0.002f) {
                    const Vec3f q(qn, qu, qf);
                    const Vec3f p = e.centre + e.frame * q;
                    if (ear_sdf(e, p, /*with_root=*/false) > 0.0f) continue;
                    // Next to the root the ear may join the head (one strip with the root's).
                    if (sdf::rounded_rectangle(p, e.root_o, e.root_e1, e.root_e2, e.root_r) <
                        kRootZone)
                        continue;
                    local.push_back(q);
                }
        for (int it = 0; it < 40; ++it) {
            float nearest = 1e3f;
            for (const Vec3f& q : local)
                nearest = std::min(
                    nearest, head_parts(g, g.ear[0].centre + g.ear[0].frame * q, false).total);
            if (nearest >= kClearance) break;
            offset += 0.0005f;
            place_ears(offset);
        }
    }

    {
        const EarGeometry& e = g.ear[0];
        float root = 0.0f;
        for (const Vec3f& c : {e.root_o, Vec3f(e.root_o + e.root_e1), Vec3f(e.root_o + e.root_e2),
                               Vec3f(e.root_o + e.root_e1 + e.root_e2)})
            root = std::max(root, (c - e.centre).norm() + e.root_r);
        const float lobe = e.lobe_c.norm() + e.lobe_r.maxCoeff();
        g.ear_bound = std::max({root, lobe, extent_up + e.disc_r.x()}) + 0.002f;
    }

    // Conservative box: the cranium, ears, nose and neck extremes plus margin.
    const float margin = 0.006f;
    const float x = std::max(g.cranium_r.x(), g.ear[0].centre.x() + g.ear_bound) + margin;
    g.bounds = Eigen::AlignedBox3f(
        Vec3f(-x, g.neck_y0 - margin, g.cranium_c.z() - g.cranium_r.z() - 0.02f),
        Vec3f(x, g.cranium_c.y() + g.cranium_r.y() + margin,
              std::max(g.bulb_c.z() + g.bulb_r, g.lip_up_c.z() + g.lip_up_r.z()) + margin));
    return g;
}

float ear_sdf(const EarGeometry& e, const Vec3f& p, bool with_root) {
    const Vec3f q = e.frame.transpose() * (p - e.centre);
    const float disc = sdf::ellipsoid(q, Vec3f::Zero(), e.disc_r);
    // Helix: a tube along the disc's elliptical rim.
    const float rho = sdf::length2(q.y() / e.rim_a, q.z() / e.rim_b);
    const float planar = sdf::length2(q.y(), q.z());
    const float local_r = rho > 1e-6f ? planar / rho : e.rim_b;
    const float rim = sdf::length2((rho - 1.0f) * local_r, q.x() - e.rim_offset) - e.rim_r;
    float d = smin(disc, rim, 0.003f);
    d = smin(d, sdf::ellipsoid(q, e.lobe_c, e.lobe_r), 0.004f);
    if (!with_root) return d;
    return smin(d, sdf::rounded_rectangle(p, e.root_o, e.root_e1, e.root_e2, e.root_r), 0.004f);
}

HeadParts head_parts(const HeadGeometry& g, const Vec3f& p, bool with_ears) {
    using namespace sdf;
    float d = smin(ellipsoid(p, g.cranium_c, g.cranium_r), ellipsoid(p, g.parietal_c, g.parietal_r),
                   0.02f);
    d = smin(d, ellipsoid(p, g.occiput_c, g.occiput_r), 0.020f);
    d = smin(d, ellipsoid(p, g.midface_c, g.midface_r), 0.025f);
    d = smin(d, ellipsoid(p, g.jaw_c, g.jaw_r), 0.020f);
    for (int k = 0; k < 2; ++k) d = smin(d, sphere(p, g.gonion_c[k], g.gonion_r), 0.030f);
    d = smin(d, ellipsoid(p, g.chin_c, g.chin_r), 0.020f);
    d = smin(d, ellipsoid(p, g.muzzle_c, g.muzzle_r), 0.015f);
    for (int k = 0; k < 2; ++k) d = smin(d, ellipsoid(p, g.cheek_c[k], g.cheek_r), 0.030f);
    for (int k = 0; k < 2; ++k)
        d = smin(d, tapered_capsule(p, g.brow_a[k], g.brow_b[k], g.brow_r, g.brow_r), 0.012f);
    d = smin(d, rounded_cylinder(p, g.neck_axis, g.neck_r, g.neck_y0, g.neck_y1, g.neck_round),
             0.030f);
    // Sockets carved, then filled by closed eyeballs so the surface stays a single shell.
    for (int k = 0; k < 2; ++k) d = ssub(d, ellipsoid(p, g.socket_c[k], g.socket_r), 0.006f);
    const float eyes = std::min(sphere(p, g.eye_c[0], g.eye_r), sphere(p, g.eye_c[1], g.eye_r));
    // Eyelids: caps of a slightly larger sphere above / below the lid planes leave an
    // almond-shaped opening.
    float lids = 1e3f;
    for (int k = 0; k < 2; ++k) {
        const float shell = sphere(p, g.eye_c[k], g.eye_r + 0.0013f);
        const float dx = std::abs(p.x() - g.eye_c[k].x());
        const float upper = g.lid_upper + 0.10f * dx - p.y();  // < 0 above the plane
        const float lower = p.y() - (g.lid_lower + 0.08f * dx);
        lids = std::min(lids, std::min(smax(shell, upper, 0.001f), smax(shell, lower, 0.001f)));
    }
    d = smin(d, smin(eyes, lids, 0.0015f), 0.003f);
    // Nose: a bridge narrower than deep, a tip bulb, alae; nostrils carved.
    const Vec3f pn(p.x() / g.nose_xscale, p.y(), p.z());
    float nose = tapered_capsule(pn, g.nasion, g.tip, g.bridge_ra, g.bridge_rb) * g.nose_xscale;
    nose = smin(nose, sphere(p, g.bulb_c, g.bulb_r), 0.006f);
    for (int k = 0; k < 2; ++k) nose = smin(nose, ellipsoid(p, g.ala_c[k], g.ala_r), 0.006f);
    d = smin(d, nose, 0.008f);
    for (int k = 0; k < 2; ++k) d = ssub(d, ellipsoid(p, g.nostril_c[k], g.nostril_r), 0.002f);
    // Lips and the mouth crease between them.
    const float lips =
        smin(ellipsoid(p, g.lip_up_c, g.lip_up_r), ellipsoid(p, g.lip_lo_c, g.lip_lo_r), 0.003f);
    d = smin(d, lips, 0.004f);
    d = ssub(d, ellipsoid(p, g.crease_c, g.crease_r), 0.0015f);
    const float without_ears = d;
    if (!with_ears) return {d, d, lips, 1e3f, eyes};
    // Ears are skipped where their bounding sphere is well beyond the blend (the disc's
    // ellipsoid bound underestimates by millimetres at most; 1 cm of margin).
    float ears = 1e3f;
    for (int k = 0; k < 2; ++k) {
        const float bound = (p - g.ear[k].centre).norm() - g.ear_bound;
        if (bound > d + 0.0025f + 0.01f)
            ears = std::min(ears, bound);
        else
            ears = std::min(ears, ear_sdf(g.ear[k], p));
    }
    // A small blend: the flap's 3.5 mm clearance to the head must stay open.
    d = smin(d, ears, 0.0025f);
    return {d, without_ears, lips, ears, eyes};
}

// ---- skin appearance ----

// Two-chromophore absorption per unit amount (RGB), and the scattering-only white.
const Vec3f kMelaninAbsorption(1.6f, 2.2f, 3.0f);
const Vec3f kHemoglobinAbsorption(0.35f, 3.6f, 3.2f);
const Vec3f kSkinWhite(0.92f, 0.90f, 0.88f);

Vec3f skin_albedo(float melanin, float hemoglobin) {
    const Vec3f tau = melanin * kMelaninAbsorption + hemoglobin * kHemoglobinAbsorption;
    return kSkinWhite.cwiseProduct(
        Vec3f(std::exp(-tau.x()), std::exp(-tau.y()), std::exp(-tau.z())));
}

float gaussian(const Vec3f& p, const Vec3f& c, float sigma) {
    return std::exp(-(p - c).squaredNorm() / (2.0f * sigma * sigma));
}

class HeadTexturer {
public:
    HeadTexturer(const HeadShape& s, const HeadGeometry& g)
        : s_(s),
          g_(g),
          seed_(derive_seed(s.seed, "head.texture")),
          tone_(monk_albedo(s.monk).cwiseQuotient(skin_albedo(s.melanin, s.hemoglobin))) {}
    // Copies: the texturer outlives the caller's shape inside head_surface_fields' closures.

    Vec3f albedo(const Vec3f& p, const Vec3f& n, float fp) const {
        // Low-frequency blotches (4 cm and 2 cm), then fine mottling.
        float m = s_.melanin * std::exp(0.15f * fbm(p, 25.0f, 3, seed_ + 1, fp));
        float h = s_.hemoglobin * std::exp(0.30f * fbm(p, 45.0f, 3, seed_ + 2, fp));
        m *= 1.0f + 0.05f * fbm(p, 400.0f, 2, seed_ + 3, fp);

        // Redder lips (sharp vermilion border), cheeks, ears, nose tip.
        const float lips = smoothstep(0.0020f, -0.0004f, lips_distance(p));
        float ear_distance = 1e3f;
        for (int k = 0; k < 2; ++k)
            if ((p - g_.ear[k].centre).norm() < g_.ear_bound + 0.01f)
                ear_distance = std::min(ear_distance, ear_sdf(g_.ear[k], p));
        const float ears = smoothstep(0.004f, 0.0f, ear_distance);
        float cheeks = 0.0f;
        for (int k = 0; k < 2; ++k)
            cheeks =
                std::max(cheeks, gaussian(p, g_.cheek_c[k] + Vec3f(0, -0.008f, 0.012f), 0.016f));
        const float nose_tip = gaussian(p, g_.bulb_c, 0.008f);
        h += 0.12f * lips + 0.030f * cheeks + 0.025f * ears + 0.025f * nose_tip;
        m *= 1.0f + 0.15f * lips;

        // Around the eyes slightly darker; brows: dark hair strands above the sockets.
        float orbit = 0.0f, brows = 0.0f;
        for (int k = 0; k < 2; ++k) {
            orbit = std::max(orbit, gaussian(p, g_.socket_c[k] - Vec3f(0, 0, 0.006f), 0.012f));
            const float side = k == 0 ? 1.0f : -1.0f;
            const float x = p.x() * side;  // towards the temple
            const float arch =
                0.0295f +
                0.0045f * std::sin(std::clamp((x - 0.010f) / 0.040f, 0.0f, 1.0f) * float(kPi)) -
                0.002f * std::max(x - 0.04f, 0.0f) / 0.01f;
            const float along = smoothstep(0.006f, 0.011f, x) * smoothstep(0.052f, 0.044f, x);
            const float across = smoothstep(0.0045f, 0.0025f, std::abs(p.y() - arch - 0.0035f));
            brows = std::max(brows, along * across * smoothstep(0.06f, 0.075f, p.z()));
        }
        // Hair strands: noise stretched along the brow (x), fine across it.
        const float strands =
            0.5f + 0.5f * fbm(Vec3f(p.x() * 0.15f, p.y(), p.z()), 900.0f, 2, seed_ + 4, fp);
        m *= 1.0f + 0.12f * orbit;

        // Freckles: sparse spots on the face (cheeks, nose, forehead), seeded density.
        if (s_.freckles > 0.0f) {
            const float face = smoothstep(0.045f, 0.075f, p.z()) *
                               smoothstep(-0.035f, -0.015f, p.y()) *
                               smoothstep(0.075f, 0.05f, p.y());
            if (face > 0.0f) {
                const Cellular c = cellular(p / 0.0032f, seed_ + 5);
                const float pick = hash_to_unit(c.id);
                if (pick < 0.55f * s_.freckles) {
                    const float r = 0.20f + 0.18f * hash_to_unit(mix64(c.id));
                    const float spot =
                        smoothstep(r, 0.6f * r, c.f1) * bandlimit_weight(2.0f * r * 0.0032f, fp);
                    m += spot * face * s_.freckles * (0.25f + 0.3f * hash_to_unit(mix64(c.id ^ 7)));
                }
            }
        }
        // The chromophore model gives the variation; the Monk swatch gives the tone.
        Vec3f a = skin_albedo(m, h).cwiseProduct(tone_).cwiseMin(Vec3f::Constant(0.95f));
        const float hair = brows * std::clamp(0.35f + 0.9f * strands, 0.0f, 1.0f);
        a = a + (s_.hair * (0.6f + 0.8f * strands) - a) * hair;

        // Eyes: sclera, iris and pupil painted by the angle from the eyeball's forward axis.
        const float eye_distance =
            std::min(sdf::sphere(p, g_.eye_c[0], g_.eye_r), sdf::sphere(p, g_.eye_c[1], g_.eye_r));
        const float on_eye = smoothstep(0.0009f, 0.0002f, eye_distance);
        if (on_eye > 0.0f) {
            const int k = p.x() > 0.0f ? 0 : 1;
            const Vec3f dir = (p - g_.eye_c[k]).normalized();
            const float angle = std::acos(std::clamp(dir.z(), -1.0f, 1.0f));
            const float iris_fibres = 0.8f + 0.4f * fbm(dir * 8.0f, 6.0f, 2, seed_ + 6, 0.0f);
            const Vec3f sclera(0.72f, 0.68f, 0.64f);
            Vec3f eye = sclera;
            eye = eye + (s_.iris * iris_fibres - eye) * smoothstep(0.56f, 0.50f, angle);
            eye = eye + (Vec3f(0.015f, 0.015f, 0.015f) - eye) * smoothstep(0.22f, 0.18f, angle);
            a = a + (eye - a) * on_eye;
        }
        return a;
    }

    float height(const Vec3f& p, const Vec3f& n, float fp) const {
        // Pores: shallow pits, at the finest scale the texture resolves (>= 3 texels).
        const float cell = std::max(0.0010f, 3.0f * fp);
        const Cellular c = cellular(p / cell, seed_ + 10);
        const float r = 0.30f + 0.12f * hash_to_unit(c.id);
        const float bump = std::max(0.0f, 1.0f - (c.f1 / r) * (c.f1 / r));
        float poriness = 1.0f;
        for (int k = 0; k < 2; ++k)
            poriness += 0.6f * gaussian(p, g_.cheek_c[k] + Vec3f(0, 0, 0.015f), 0.02f);
        poriness += 0.8f * gaussian(p, g_.bulb_c, 0.012f);
        const float lips = smoothstep(0.0015f, -0.0005f, lips_distance(p));
        poriness *= 1.0f - 0.85f * lips;
        float h = -0.000035f * poriness * bump * bump;
        // Fine grain (2 mm and finer).
        h += 0.000008f * fbm(p, 500.0f, 3, seed_ + 11, fp);
        // Forehead wrinkles: horizontal creases with a wavy phase, fading at temples and brows.
        const float forehead =
            smoothstep(0.042f, 0.050f, p.y()) * smoothstep(0.092f, 0.075f, p.y()) *
            smoothstep(0.055f, 0.030f, std::abs(p.x())) * smoothstep(0.055f, 0.075f, p.z());
        if (forehead > 0.0f && s_.wrinkles > 0.0f) {
            const float wavelength = 0.0062f + 0.0015f * hash_to_unit(seed_);
            const float wander = 0.0016f * fbm(p, 45.0f, 2, seed_ + 12, 0.0f);
            const float phase = (p.y() + wander) / wavelength;
            const float x = phase - std::floor(phase) - 0.5f;
            const float width = 0.12f;
            const float crease = std::exp(-(x * x) / (width * width)) *
                                 bandlimit_weight(2.0f * width * wavelength, fp);
            // Lines break up along their length.
            const float breaks = smoothstep(-0.3f, 0.3f, fbm(p, 90.0f, 2, seed_ + 13, 0.0f) + 0.2f);
            h -= 0.00009f * s_.wrinkles * forehead * crease * breaks;
        }
        // Vertical lip lines.
        if (lips > 0.0f) {
            const float phase = p.x() / 0.0011f + 0.6f * fbm(p, 300.0f, 1, seed_ + 14, 0.0f);
            const float x = phase - std::floor(phase) - 0.5f;
            h -=
                0.00002f * lips * std::exp(-(x * x) / 0.02f) * bandlimit_weight(0.0011f * 0.3f, fp);
        }
        return h;
    }

    float roughness(const Vec3f& p, const Vec3f& n, float fp) const {
        // Multiplier of material.roughness: oilier T-zone, smoother lips, wet eyes.
        const float t_zone =
            std::max(gaussian(p, g_.bulb_c, 0.015f), gaussian(p, Vec3f(0, 0.065f, 0.085f), 0.02f));
        const float lips = smoothstep(0.0015f, -0.0005f, lips_distance(p));
        float eyes = 0.0f;
        for (int k = 0; k < 2; ++k)
            eyes =
                std::max(eyes, smoothstep(0.0009f, 0.0002f, sdf::sphere(p, g_.eye_c[k], g_.eye_r)));
        float r = 0.95f + 0.05f * fbm(p, 80.0f, 2, seed_ + 20, fp);
        r *= 1.0f - 0.15f * t_zone;
        r *= 1.0f - 0.20f * lips;
        r = r + (0.30f - r) * eyes;
        return std::clamp(r, 0.05f, 1.0f);
    }

private:
    float lips_distance(const Vec3f& p) const {
        return sdf::smin(sdf::ellipsoid(p, g_.lip_up_c, g_.lip_up_r),
                         sdf::ellipsoid(p, g_.lip_lo_c, g_.lip_lo_r), 0.003f);
    }

    HeadShape s_;
    HeadGeometry g_;
    uint64_t seed_;
    Vec3f tone_;  // per channel: the Monk swatch over the base chromophore albedo
};

}  // namespace

void set_skin_tone(HeadShape& s, float level) {
    s.monk = std::clamp(level, 1.0f, float(kMonkLevels));
    const auto lum = [](const Vec3f& c) {
        return 0.2126f * c.x() + 0.7152f * c.y() + 0.0722f * c.z();
    };
    const float target = lum(monk_albedo(s.monk));
    float lo = 0.0f, hi = 8.0f;  // luminance falls monotonically with melanin
    for (int i = 0; i < 40; ++i) {
        const float mid = 0.5f * (lo + hi);
        (lum(skin_albedo(mid, s.hemoglobin)) > target ? lo : hi) = mid;
    }
    s.melanin = 0.5f * (lo + hi);
}

HeadShape make_head_shape(uint64_t seed) {
    Rng rng(derive_seed(seed, "head.shape"));
    HeadShape s;
    s.seed = seed;
    s.width = rng.uniform(0.92f, 1.08f);
    s.length = rng.uniform(0.94f, 1.06f);
    s.crown = rng.uniform(0.94f, 1.06f);
    s.jaw_width = rng.uniform(0.88f, 1.12f);
    s.jaw_drop = rng.uniform(0.92f, 1.08f);
    s.chin = rng.uniform(0.7f, 1.3f);
    s.nose_length = rng.uniform(0.85f, 1.15f);
    s.nose_width = rng.uniform(0.8f, 1.25f);
    s.nose_projection = rng.uniform(0.8f, 1.2f);
    s.lip_fullness = rng.uniform(0.75f, 1.3f);
    s.mouth_width = rng.uniform(0.88f, 1.12f);
    s.ear_size = rng.uniform(0.9f, 1.12f);
    s.ear_flare_deg = rng.uniform(10.0f, 22.0f);
    s.ear_tilt_deg = rng.uniform(5.0f, 18.0f);
    s.eye_spacing = rng.uniform(0.95f, 1.05f);
    s.socket_depth = rng.uniform(0.8f, 1.2f);
    s.brow = rng.uniform(0.6f, 1.4f);
    s.cheek = rng.uniform(0.7f, 1.3f);
    s.neck = rng.uniform(0.9f, 1.1f);

    Rng skin(derive_seed(seed, "head.skin"));
    const float level = skin.uniform(1.0f, float(kMonkLevels));
    s.hemoglobin = skin.uniform(0.03f, 0.08f);
    set_skin_tone(s, level);
    // About a third of heads have no freckles; they show less on darker skin.
    const float f = skin.uniform();
    s.freckles = f < 0.35f ? 0.0f : skin.uniform(0.2f, 1.0f) * (s.melanin < 0.3f ? 1.0f : 0.4f);
    s.wrinkles = skin.uniform(0.2f, 1.0f);
    const Vec3f irises[] = {{0.20f, 0.10f, 0.04f}, {0.09f, 0.05f, 0.02f}, {0.28f, 0.20f, 0.07f},
                            {0.14f, 0.24f, 0.10f}, {0.12f, 0.22f, 0.36f}, {0.24f, 0.27f, 0.29f}};
    s.iris = irises[skin.uniform_int(0, 5)] * skin.uniform(0.8f, 1.2f);
    // Brow hair: darker palettes for darker skin.
    const Vec3f hairs[] = {{0.020f, 0.015f, 0.012f},
                           {0.050f, 0.030f, 0.020f},
                           {0.100f, 0.060f, 0.035f},
                           {0.160f, 0.060f, 0.030f},
                           {0.300f, 0.210f, 0.120f}};
    s.hair = hairs[skin.uniform_int(0, s.melanin > 0.4f ? 1 : 4)] * skin.uniform(0.85f, 1.15f);
    s.roughness = skin.uniform(0.35f, 0.45f);
    for (int c = 0; c < 3; ++c)
        s.mfp_mm[c] = Vec3f(3.67f, 1.37f, 0.68f)[c] * skin.uniform(0.85f, 1.15f);
    return s;
}

HeadLandmarks head_landmarks(const HeadShape& shape) {
    const HeadGeometry g = build_geometry(shape);
    HeadLandmarks l;
    l.nose_tip = g.bulb_c + Vec3f(0.0f, 0.0f, g.bulb_r);
    l.mouth = g.crease_c;
    l.chin = g.chin_c + Vec3f(0.0f, 0.0f, g.chin_r.z());
    const float fy = 0.070f;
    l.forehead =
        Vec3f(0.0f, fy,
              g.cranium_c.z() +
                  g.cranium_r.z() *
                      std::sqrt(1.0f - std::pow((fy - g.cranium_c.y()) / g.cranium_r.y(), 2.0f)));
    for (int k = 0; k < 2; ++k) {
        l.eye[k] = g.eye_c[k] + Vec3f(0.0f, 0.0f, g.eye_r);
        l.cheek[k] = g.cheek_c[k] + Vec3f(0.0f, 0.0f, g.cheek_r.z());
        l.ear_centre[k] = g.ear[k].centre;
        l.ear_flap[k] = g.ear[k].flap;
        l.ear_normal[k] = g.ear[k].frame.col(0);
    }
    l.ear_half_thickness = g.ear[0].disc_r.x();
    return l;
}

ScalarField head_sdf(const HeadShape& shape) {
    auto g = std::make_shared<const HeadGeometry>(build_geometry(shape));
    return [g](const Vec3f& p) { return head_parts(*g, p).total; };
}

SurfaceFields head_surface_fields(const HeadShape& shape, bool with_roughness) {
    auto t = std::make_shared<const HeadTexturer>(shape, build_geometry(shape));
    SurfaceFields fields;
    fields.albedo = [t](const Vec3f& p, const Vec3f& n, float fp) { return t->albedo(p, n, fp); };
    fields.height = [t](const Vec3f& p, const Vec3f& n, float fp) { return t->height(p, n, fp); };
    if (with_roughness)
        fields.roughness = [t](const Vec3f& p, const Vec3f& n, float fp) {
            return t->roughness(p, n, fp);
        };
    return fields;
}

ProceduralHead make_procedural_head(const HeadOptions& options) {
    const std::string where = fmt::format("procedural head (seed {})", options.seed);
    if (options.texture_size < 64 || options.texture_size > 8192)
        fail(where, "texture size {} out of range (expected 64..8192)", options.texture_size);
    if (!(options.cell_mm >= 0.5f && options.cell_mm <= 8.0f))
        fail(where, "mesh cell {} mm out of range (expected 0.5..8)", options.cell_mm);

    ProceduralHead head;
    head.shape = make_head_shape(options.seed);
    if (options.monk_level != 0.0f) {
        if (!(options.monk_level >= 1.0f && options.monk_level <= float(kMonkLevels)))
            fail(where, "Monk skin tone level {} out of range (expected 1..10)",
                 options.monk_level);
        set_skin_tone(head.shape, options.monk_level);
    }
    const HeadGeometry geometry = build_geometry(head.shape);
    const SurfaceFields fields = head_surface_fields(head.shape, options.roughness_map);
    SdfAssetOptions build;
    build.bounds = geometry.bounds;
    build.cell = options.cell_mm * 1e-3f;
    build.target_triangles = options.target_triangles;
    build.texture_size = options.texture_size;
    build.front_weight = 1.4f;
    build.where = where;
    SdfAsset built = build_sdf_asset([&](const Vec3f& p) { return head_parts(geometry, p).total; },
                                     fields, build);

    head.asset = std::move(built.asset);
    head.translation = built.translation;
    head.stats = built.stats;
    head.landmarks = head_landmarks(head.shape);
    HeadLandmarks& l = head.landmarks;
    for (Vec3f* p :
         {&l.nose_tip, &l.mouth, &l.chin, &l.forehead, &l.eye[0], &l.eye[1], &l.cheek[0],
          &l.cheek[1], &l.ear_centre[0], &l.ear_centre[1], &l.ear_flap[0], &l.ear_flap[1]})
        *p += head.translation;

    Material& m = head.asset.material;
    m.type = "skin";
    m.albedo = Vec3f::Ones();  // the albedo map carries the colour
    m.roughness = head.shape.roughness;
    m.ior = 1.4f;
    m.mfp_mm = head.shape.mfp_mm;
    return head;
}

}  // namespace lsf::data
