#include "core/skydome.h"

#include "core/json.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/parallel.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace lsf {

namespace {

// ---------------------------------------------------------------------------------------------
// Sample geometry. The (possibly supersampled) map is a virtual Ws x Hs grid; sample (I, J)
// carries source pixel (I / s, J / s). Directions are in the world frame, in double: rotating
// about +Y only shifts phi, phi_world = 2 pi (u - 0.5) - rotation.

struct SampleGrid {
    int s = 1, Ws = 0, Hs = 0;
    std::vector<double> sin_phi, cos_phi;      // per sample column, world frame
    std::vector<double> sin_theta, cos_theta;  // per sample row
    std::vector<double> omega;                 // per sample row: exact solid angle
};

SampleGrid make_sample_grid(const EnvMap& env, int s) {
    SampleGrid g;
    g.s = s;
    g.Ws = env.width() * s;
    g.Hs = env.height() * s;
    const double rotation = double(env.rotation_deg()) * kPi / 180.0;
    g.sin_phi.resize(static_cast<size_t>(g.Ws));
    g.cos_phi.resize(static_cast<size_t>(g.Ws));
    for (int I = 0; I < g.Ws; ++I) {
        const double phi = kTwoPi * ((I + 0.5) / g.Ws - 0.5) - rotation;
        g.sin_phi[size_t(I)] = std::sin(phi);
        g.cos_phi[size_t(I)] = std::cos(phi);
    }
    g.sin_theta.resize(static_cast<size_t>(g.Hs));
    g.cos_theta.resize(static_cast<size_t>(g.Hs));
    g.omega.resize(static_cast<size_t>(g.Hs));
    for (int J = 0; J < g.Hs; ++J) {
        const double theta = kPi * (J + 0.5) / g.Hs;
        g.sin_theta[size_t(J)] = std::sin(theta);
        g.cos_theta[size_t(J)] = std::cos(theta);
        g.omega[size_t(J)] = EnvMap::pixel_solid_angle(J, g.Ws, g.Hs);
    }
    return g;
}

// ---------------------------------------------------------------------------------------------
// Nearest-candidate acceleration: a Gv x Gu lat-long grid over the map's (u, v); each grid cell
// lists every candidate that can be nearest to some point of the cell.
//
// For a cell with centre c and angular radius r (max angle from c to a point of the cell), let
// d = angle(c, nearest candidate to c). Any point p of the cell has a candidate within d + r,
// and a candidate q can only beat it if angle(q, c) <= angle(q, p) + r <= d + 2 r. The list is
// every candidate within d + 2 r + kListMargin of c. kListMargin (0.06 degrees) dwarfs the
// rounding of the double dot products, so the winner is the same as the brute-force scan's.
// On a lat-long rectangle (width <= pi in phi) the farthest point from the centre is a corner:
// along a parallel the angle grows with |delta phi|, along a meridian it is unimodal.

constexpr double kListMargin = 1e-3;  // rad

struct CandidateGrid {
    int Gu = 0, Gv = 0;
    std::vector<int> offsets;           // Gu * Gv + 1
    std::vector<int> lists;             // candidate indices, increasing within a cell
    std::vector<int> row_min, row_max;  // per grid row: index range of its lists (accumulators)
};

CandidateGrid make_candidate_grid(const std::vector<Vec3d>& cand, double rotation) {
    const int N = int(cand.size());
    CandidateGrid grid;
    grid.Gv = std::clamp(int(std::ceil(2.0 * std::sqrt(double(N)))), 4, 1024);
    grid.Gu = 2 * grid.Gv;
    // Fibonacci candidates have strictly decreasing y, hence non-decreasing theta with index;
    // rotation about +Y keeps y.
    std::vector<double> theta(static_cast<size_t>(N));
    for (int k = 0; k < N; ++k)
        theta[size_t(k)] = std::acos(std::clamp(cand[size_t(k)].y(), -1.0, 1.0));

    // phi of every grid column edge (even entries) and centre (odd entries), world frame.
    const int Gu = grid.Gu, Gv = grid.Gv;
    std::vector<double> sin_phi(size_t(2 * Gu + 1)), cos_phi(size_t(2 * Gu + 1));
    for (int e = 0; e <= 2 * Gu; ++e) {
        const double phi = kTwoPi * (0.5 * e / Gu - 0.5) - rotation;
        sin_phi[size_t(e)] = std::sin(phi);
        cos_phi[size_t(e)] = std::cos(phi);
    }

    // One task per grid row; each row's lists are concatenated afterwards in row order.
    std::vector<std::vector<int>> row_lists(static_cast<size_t>(Gv));
    std::vector<std::vector<int>> row_counts(static_cast<size_t>(Gv));
    parallel_for(0, Gv, 1, [&](int64_t gr) {
        const double theta_ab[3] = {kPi * double(gr) / Gv, kPi * (double(gr) + 0.5) / Gv,
                                    kPi * double(gr + 1) / Gv};
        double st[3], ct[3];
        for (int t = 0; t < 3; ++t) {
            st[t] = std::sin(theta_ab[t]);
            ct[t] = std::cos(theta_ab[t]);
        }
        const double theta_c = theta_ab[1];
        std::vector<int>& out = row_lists[size_t(gr)];
        std::vector<int>& counts = row_counts[size_t(gr)];
        counts.resize(size_t(Gu));
        int previous = -1;  // the last cell's nearest candidate: a tight first guess
        for (int gc = 0; gc < Gu; ++gc) {
            auto dir = [&](int t, int e) {
                return Vec3d(st[t] * sin_phi[size_t(e)], ct[t], -st[t] * cos_phi[size_t(e)]);
            };
            const Vec3d centre = dir(1, 2 * gc + 1);
            // Corners (and, for safety, edge midpoints).
            double min_dot = 1.0;
            for (int t = 0; t < 3; ++t)
                for (int e = 2 * gc; e <= 2 * gc + 2; ++e)
                    min_dot = std::min(min_dot, centre.dot(dir(t, e)));
            const double r = std::acos(std::clamp(min_dot, -1.0, 1.0));

            // Nearest candidate to the centre: scan outwards in index from theta_c; |theta_k -
            // theta_c| bounds the angle from below and grows monotonically on each side.
            // Compared by dot product, one acos per improvement.
            double best_dot = -2.0, d = kPi;
            auto visit = [&](int k) {
                const double dot = centre.dot(cand[size_t(k)]);
                if (dot > best_dot) {
                    best_dot = dot;
                    d = std::acos(std::clamp(dot, -1.0, 1.0));
                    previous = k;
                }
            };
            if (previous >= 0) visit(previous);
            const int start =
                int(std::lower_bound(theta.begin(), theta.end(), theta_c) - theta.begin());
            for (int k = start; k < N && theta[size_t(k)] - theta_c <= d; ++k) visit(k);
            for (int k = start - 1; k >= 0 && theta_c - theta[size_t(k)] <= d; --k) visit(k);

            const double R = d + 2.0 * r + kListMargin;
            const double cos_R = R >= kPi ? -2.0 : std::cos(R);
            const int lo =
                int(std::lower_bound(theta.begin(), theta.end(), theta_c - R) - theta.begin());
            const int hi =
                int(std::upper_bound(theta.begin(), theta.end(), theta_c + R) - theta.begin());
            const size_t before = out.size();
            for (int k = lo; k < hi; ++k)
                if (centre.dot(cand[size_t(k)]) >= cos_R) out.push_back(k);
            LSF_CHECK_GT(out.size(), before);
            counts[size_t(gc)] = int(out.size() - before);
        }
    });

    grid.offsets.assign(size_t(Gu) * Gv + 1, 0);
    grid.row_min.assign(static_cast<size_t>(Gv), N);
    grid.row_max.assign(static_cast<size_t>(Gv), -1);
    for (int gr = 0; gr < Gv; ++gr) {
        for (int gc = 0; gc < Gu; ++gc) {
            const size_t c = size_t(gr) * Gu + gc;
            grid.offsets[c + 1] = grid.offsets[c] + row_counts[size_t(gr)][size_t(gc)];
        }
        const auto& l = row_lists[size_t(gr)];
        grid.lists.insert(grid.lists.end(), l.begin(), l.end());
        grid.row_min[size_t(gr)] = *std::min_element(l.begin(), l.end());
        grid.row_max[size_t(gr)] = *std::max_element(l.begin(), l.end());
    }
    return grid;
}

// Per-candidate sums of one chunk: solid angle and the 9 x RGB SH moments, for candidate
// indices [first, first + count).
struct CellSums {
    int first = 0, count = 0;
    std::vector<double> omega;  // count
    std::vector<double> sh;     // count * 27, [k][coefficient][channel]
};

// A run of consecutive samples of one row that share a candidate. Along a row theta is fixed,
// so every Y_k(theta, phi) is f_k(theta) times one of 1, sin phi, cos phi, cos^2 phi,
// sin phi cos phi (sin^2 = 1 - cos^2): the run sums L times those five (15 numbers in
// registers) and expands them into the 27 moments once per run instead of once per sample.
struct RowRun {
    int candidate = -1;
    int64_t samples = 0;
    Vec3d S1 = Vec3d::Zero(), Ss = Vec3d::Zero(), Sc = Vec3d::Zero(), Scc = Vec3d::Zero(),
          Ssc = Vec3d::Zero();

    void add(const Vec3d& L, double sp, double cp) {
        ++samples;
        S1 += L;
        Ss += L * sp;
        Sc += L * cp;
        Scc += L * (cp * cp);
        Ssc += L * (sp * cp);
    }

    // d = (st sp, ct, -st cp); the moment of Y_k is omega * f_k * (sum of L g_k).
    void flush(CellSums& acc, double st, double ct, double omega) {
        if (candidate < 0) return;
        const size_t local = size_t(candidate - acc.first);
        acc.omega[local] += double(samples) * omega;
        const Vec3d Sss = S1 - Scc;
        const Vec3d m[9] = {
            kShY00 * S1,                              // 1
            kShY1 * ct * S1,                          // y
            -kShY1 * st * Sc,                         // z
            kShY1 * st * Ss,                          // x
            kShY2a * st * ct * Ss,                    // x y
            -kShY2a * ct * st * Sc,                   // y z
            kShY20 * (3.0 * st * st * Scc - S1),      // 3 z^2 - 1
            -kShY2a * st * st * Ssc,                  // x z
            kShY22 * (st * st * Sss - ct * ct * S1),  // x^2 - y^2
        };
        double* sh = acc.sh.data() + local * 27;
        for (int k = 0; k < 9; ++k)
            for (int ch = 0; ch < 3; ++ch) sh[3 * k + ch] += omega * m[k][ch];
        *this = RowRun();
    }
};

SkyDomeCells accumulate_cells(const EnvMap& env, const std::vector<Vec3d>& cand, int s,
                              bool brute_force) {
    const int N = int(cand.size());
    const SampleGrid g = make_sample_grid(env, s);
    const double rotation = double(env.rotation_deg()) * kPi / 180.0;
    CandidateGrid grid;
    if (!brute_force) grid = make_candidate_grid(cand, rotation);

    // Grid cell of every sample column / row, from its exact (u, v).
    std::vector<int> col_cell(static_cast<size_t>(g.Ws)), row_cell(static_cast<size_t>(g.Hs));
    if (!brute_force) {
        for (int I = 0; I < g.Ws; ++I)
            col_cell[size_t(I)] = std::min(int((I + 0.5) / g.Ws * grid.Gu), grid.Gu - 1);
        for (int J = 0; J < g.Hs; ++J)
            row_cell[size_t(J)] = std::min(int((J + 0.5) / g.Hs * grid.Gv), grid.Gv - 1);
    }
    std::vector<int> all(static_cast<size_t>(N));
    std::iota(all.begin(), all.end(), 0);

    // Fixed chunks of sample rows (sizes only, never the thread count), reduced in order.
    const int64_t chunk_rows = std::max<int64_t>(1, (g.Hs + 63) / 64);
    const int64_t chunks = (g.Hs + chunk_rows - 1) / chunk_rows;
    std::vector<CellSums> partial(static_cast<size_t>(chunks));
    const Image& image = env.image();

    parallel_chunks(g.Hs, chunk_rows, [&](int64_t chunk, int64_t J0, int64_t J1) {
        CellSums& acc = partial[size_t(chunk)];
        if (brute_force) {
            acc.first = 0;
            acc.count = N;
        } else {
            int lo = N, hi = -1;
            for (int gr = row_cell[size_t(J0)]; gr <= row_cell[size_t(J1 - 1)]; ++gr) {
                lo = std::min(lo, grid.row_min[size_t(gr)]);
                hi = std::max(hi, grid.row_max[size_t(gr)]);
            }
            acc.first = lo;
            acc.count = hi - lo + 1;
        }
        acc.omega.assign(static_cast<size_t>(acc.count), 0.0);
        acc.sh.assign(size_t(acc.count) * 27, 0.0);

        for (int64_t J = J0; J < J1; ++J) {
            const double st = g.sin_theta[size_t(J)], ct = g.cos_theta[size_t(J)];
            const float* src_row = image.at(0, int(J / s));
            const int* row_lists =
                brute_force ? nullptr : grid.offsets.data() + row_cell[size_t(J)] * grid.Gu;
            RowRun run;
            for (int I = 0; I < g.Ws; ++I) {
                const double sp = g.sin_phi[size_t(I)], cp = g.cos_phi[size_t(I)];
                const Vec3d d(st * sp, ct, -st * cp);
                const int* begin;
                const int* end;
                if (brute_force) {
                    begin = all.data();
                    end = all.data() + N;
                } else {
                    const int c = col_cell[size_t(I)];
                    begin = grid.lists.data() + row_lists[c];
                    end = grid.lists.data() + row_lists[c + 1];
                }
                // Nearest = largest dot; ties go to the lowest index (lists are increasing).
                int best = *begin;
                double best_dot = d.dot(cand[size_t(best)]);
                for (const int* q = begin + 1; q < end; ++q) {
                    const double dot = d.dot(cand[size_t(*q)]);
                    if (dot > best_dot) {
                        best_dot = dot;
                        best = *q;
                    }
                }
                if (best != run.candidate) {
                    run.flush(acc, st, ct, g.omega[size_t(J)]);
                    run.candidate = best;
                }
                const float* p = src_row + (I / s) * 3;
                run.add(Vec3d(p[0], p[1], p[2]), sp, cp);
            }
            run.flush(acc, st, ct, g.omega[size_t(J)]);
        }
    });

    SkyDomeCells cells;
    cells.supersampling = s;
    cells.solid_angle.assign(static_cast<size_t>(N), 0.0);
    cells.moments.assign(static_cast<size_t>(N), sh_zero<double, 9>());
    for (const CellSums& acc : partial) {
        for (int q = 0; q < acc.count; ++q) {
            const size_t k = size_t(acc.first + q);
            cells.solid_angle[k] += acc.omega[size_t(q)];
            for (int c = 0; c < 9; ++c)
                for (int ch = 0; ch < 3; ++ch)
                    cells.moments[k][size_t(c)][ch] += acc.sh[size_t(q) * 27 + 3 * c + ch];
        }
    }
    const double scale = env.scale();
    for (auto& m : cells.moments)
        for (auto& c : m) c *= scale;
    cells.empty_cells = int(std::count(cells.solid_angle.begin(), cells.solid_angle.end(), 0.0));
    return cells;
}

const char* mode_name(IntensityMode mode) {
    return mode == IntensityMode::EnergyKeeping ? "energy_keeping" : "paper_clip";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Cells

Vec3d SkyDomeCells::luminance_centroid(int k) const {
    // Y_1m = Y_1 {y, z, x}: the degree-1 moments are Y_1 sum L Omega d per channel.
    const SH9d& m = moments[size_t(k)];
    return Vec3d(luminance(m[3]), luminance(m[1]), luminance(m[2])) * (1.0 / kShY1);
}

SkyDomeCells skydome_cells(const EnvMap& env, int candidates, int min_samples_per_cell,
                           bool brute_force) {
    if (env.empty()) fail("SkyDome", "environment map is empty");
    if (candidates < 1) fail("SkyDome", "candidates is {}; expected >= 1", candidates);
    if (min_samples_per_cell < 1)
        fail("SkyDome", "min_samples_per_cell is {}; expected >= 1", min_samples_per_cell);
    std::vector<Vec3d> cand(static_cast<size_t>(candidates));
    for (int k = 0; k < candidates; ++k)
        cand[size_t(k)] = fibonacci_direction(k, candidates).cast<double>().normalized();

    // Supersampling: the largest (equator) sample must be at most 1 / min_samples_per_cell of a
    // cell, Omega_sample ~ 2 pi^2 / (W H s^2) <= 4 pi / (N m).
    const double W = env.width(), H = env.height();
    int s = std::max(
        1, int(std::ceil(std::sqrt(kPi * candidates * min_samples_per_cell / (2.0 * W * H)))));
    // Never more than ~2^26 samples; past that an empty cell is reported, not chased.
    const auto fits = [&](int s_try) { return W * H * double(s_try) * s_try <= double(1 << 26); };
    while (s > 1 && !fits(s)) --s;
    SkyDomeCells cells = accumulate_cells(env, cand, s, brute_force);
    while (cells.empty_cells > 0 && fits(2 * s)) {
        s *= 2;
        cells = accumulate_cells(env, cand, s, brute_force);
    }
    // Exactly the visibility cache's directions (the normalised doubles above are for the
    // nearest-candidate search only).
    cells.directions.resize(static_cast<size_t>(candidates));
    for (int k = 0; k < candidates; ++k)
        cells.directions[size_t(k)] = fibonacci_direction(k, candidates);
    if (cells.empty_cells > 0)
        spdlog::warn(
            "SkyDome: {} of {} Voronoi cells received no pixel ({} x {} map, {}x{} "
            "supersampling)",
            cells.empty_cells, candidates, env.width(), env.height(), s, s);
    return cells;
}

// ---------------------------------------------------------------------------------------------
// Settings

void SkyDomeSettings::validate(const std::string& where) const {
    require_field(candidates >= 1 && candidates <= (1 << 20), where, "candidates", "1 .. 1048576",
                  candidates);
    require_field(std::isfinite(tau_I), where, "tau_I", "a finite number", tau_I);
    require_field(tau_w >= 0.0f && tau_w <= 1.0f, where, "tau_w", "a share in [0, 1]", tau_w);
    require_field(K_max >= 0, where, "K_max", ">= 0", K_max);
    require_field(min_energy_in_lights >= 0.0f && min_energy_in_lights <= 1.0f, where,
                  "min_energy_in_lights", "a share in [0, 1]", min_energy_in_lights);
    require_field(min_samples_per_cell >= 1 && min_samples_per_cell <= 4096, where,
                  "min_samples_per_cell", "1 .. 4096", min_samples_per_cell);
}

nlohmann::json SkyDomeSettings::to_json() const {
    return {{"candidates", candidates},
            {"intensity_mode", mode_name(intensity_mode)},
            {"tau_I", tau_I},
            {"tau_w", tau_w},
            {"K_max", K_max},
            {"min_energy_in_lights", min_energy_in_lights},
            {"min_samples_per_cell", min_samples_per_cell}};
}

SkyDomeSettings SkyDomeSettings::from_json(const nlohmann::json& j, const std::string& where) {
    JsonObject r(j, where, "a JSON object of SkyDome settings");
    SkyDomeSettings s;
    r.integer("candidates", s.candidates);
    r.choice("intensity_mode", s.intensity_mode,
             {{"energy_keeping", IntensityMode::EnergyKeeping},
              {"paper_clip", IntensityMode::PaperClip}});
    r.number("tau_I", s.tau_I);
    r.number("tau_w", s.tau_w);
    r.integer("K_max", s.K_max);
    r.number("min_energy_in_lights", s.min_energy_in_lights);
    r.integer("min_samples_per_cell", s.min_samples_per_cell);
    r.finish();
    s.validate(where);
    return s;
}

nlohmann::json SkyDomeStats::to_json() const {
    return {{"total_energy_rgb", {total_energy_rgb[0], total_energy_rgb[1], total_energy_rgb[2]}},
            {"total_energy", total_energy},
            {"kept_fraction", kept_fraction},
            {"clipped_fraction", clipped_fraction},
            {"residual_fraction", residual_fraction},
            {"intensity_threshold", intensity_threshold},
            {"candidates", candidates},
            {"kept_lights", kept_lights},
            {"hot_candidates", hot_candidates},
            {"centroid_lights", centroid_lights},
            {"clipped_lights", clipped_lights},
            {"supersampling", supersampling},
            {"empty_cells", empty_cells}};
}

// ---------------------------------------------------------------------------------------------
// Light set

Vec3d LightSet::light_energy() const {
    Vec3d sum = Vec3d::Zero();
    for (const Vec3f& e : L_Omega) sum += e.cast<double>();
    return sum;
}

Vec3d LightSet::residual_energy() const { return sh_integral(sh_cast<double>(residual)); }

LightSet build_skydome(const EnvMap& env, const SkyDomeSettings& settings) {
    settings.validate();
    const SkyDomeCells cells =
        skydome_cells(env, settings.candidates, settings.min_samples_per_cell);
    const int N = settings.candidates;

    LightSet set;
    set.settings = settings;
    SkyDomeStats& st = set.stats;
    st.candidates = N;
    st.supersampling = cells.supersampling;
    st.empty_cells = cells.empty_cells;

    // Per-candidate radiance x solid angle, its luminance energy, and the cell-mean luminance.
    std::vector<Vec3d> L_Omega(static_cast<size_t>(N));
    std::vector<double> energy(static_cast<size_t>(N));
    for (int k = 0; k < N; ++k) {
        L_Omega[size_t(k)] = cells.L_Omega(k);
        energy[size_t(k)] = luminance(L_Omega[size_t(k)]);
        st.total_energy_rgb += L_Omega[size_t(k)];
    }
    st.total_energy = luminance(st.total_energy_rgb);
    if (!(st.total_energy > 0.0)) return set;  // black map: no lights, zero residual

    // 3. Intensity threshold against the map-mean luminance (sum of Omega_k = 4 pi).
    const double mean_luminance = st.total_energy / (4.0 * kPi);
    st.intensity_threshold = settings.tau_I > 0.0f ? settings.tau_I * mean_luminance
                                                   : std::numeric_limits<double>::infinity();
    std::vector<double> keep_scale(static_cast<size_t>(N), 1.0);  // PaperClip: clipped / original
    std::vector<char> hot(static_cast<size_t>(N), 0);
    double clipped = 0.0;
    for (int k = 0; k < N; ++k) {
        const double omega = cells.solid_angle[size_t(k)];
        if (!(omega > 0.0) || energy[size_t(k)] <= st.intensity_threshold * omega) continue;
        hot[size_t(k)] = 1;
        ++st.hot_candidates;
        if (settings.intensity_mode == IntensityMode::PaperClip) {
            const double f = st.intensity_threshold * omega / energy[size_t(k)];
            clipped += (1.0 - f) * energy[size_t(k)];
            keep_scale[size_t(k)] = f;
            energy[size_t(k)] *= f;
            L_Omega[size_t(k)] *= f;
            ++st.clipped_lights;
        }
    }
    const bool keep_hot = settings.intensity_mode == IntensityMode::EnergyKeeping;

    // 4. Importance threshold: decreasing energy (hot centroid lights first), ties by index.
    std::vector<int> order(static_cast<size_t>(N));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        const bool ha = keep_hot && hot[size_t(a)], hb = keep_hot && hot[size_t(b)];
        if (ha != hb) return ha;
        if (energy[size_t(a)] != energy[size_t(b)]) return energy[size_t(a)] > energy[size_t(b)];
        return a < b;
    });
    const double target = double(settings.min_energy_in_lights) * (st.total_energy - clipped);
    const double min_share_energy = double(settings.tau_w) * st.total_energy;
    std::vector<char> kept(static_cast<size_t>(N), 0);
    std::vector<int> kept_order;
    double kept_energy = 0.0;
    for (int k : order) {
        if (int(kept_order.size()) >= settings.K_max) break;
        if (!(energy[size_t(k)] > 0.0)) break;
        const bool is_centroid = keep_hot && hot[size_t(k)];
        if (!is_centroid && energy[size_t(k)] < min_share_energy && kept_energy >= target) break;
        kept[size_t(k)] = 1;
        kept_order.push_back(k);
        kept_energy += energy[size_t(k)];
    }
    std::stable_sort(kept_order.begin(), kept_order.end(),
                     [&](int a, int b) { return energy[size_t(a)] > energy[size_t(b)]; });

    for (int k : kept_order) {
        Vec3d dir = cells.directions[size_t(k)].cast<double>();
        if (keep_hot && hot[size_t(k)]) {
            const Vec3d centroid = cells.luminance_centroid(k);
            if (centroid.norm() > 0.0) dir = centroid.normalized();
            ++st.centroid_lights;
        }
        set.directions.push_back(dir.cast<float>());
        set.L_Omega.push_back(L_Omega[size_t(k)].cast<float>());
        set.solid_angle.push_back(float(cells.solid_angle[size_t(k)]));
        set.candidate_index.push_back(k);
    }
    st.kept_lights = int(kept_order.size());

    // 5. Residual: the dropped cells' pixel-exact projection (clipped cells at their clipped
    // radiance).
    SH9d residual = sh_zero<double, 9>();
    for (int k = 0; k < N; ++k) {
        if (kept[size_t(k)]) continue;
        for (size_t c = 0; c < 9; ++c)
            residual[c] += cells.moments[size_t(k)][c] * keep_scale[size_t(k)];
    }
    set.residual = sh_cast<float>(residual);
    st.kept_fraction = kept_energy / st.total_energy;
    st.clipped_fraction = clipped / st.total_energy;
    st.residual_fraction = luminance(sh_integral(residual)) / st.total_energy;
    return set;
}

}  // namespace lsf
