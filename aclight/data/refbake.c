/*
 * refbake.c: a compiled reference for `aclight bench`: retail's vertex colour (§2-§4 of
 * docs/lighting-models.md) with a per-cell AABB cull, written plainly, as a native port
 * would be. aclight builds it with the system C compiler (-O2 -ffp-contract=off, so no
 * multiply-add is fused and each operation rounds as numpy's does) and times its own
 * methods against it; it is not used to compute any result aclight reports.
 *
 * Per cell: the static point lights turned into the cell's frame, R^T (L - o); the lights
 * whose range sphere (R = 1.3 F, with cull margin) meets the box of the cell's vertices
 * (cell frame) are kept. Per vertex, in the cell's frame with the raw normal N:
 *
 *   D = L - P, d = |D|, w = (0.5 d + N.D) / 1.5, a = w/d (d^2 <= 1) or w/(d^2 d),
 *   s = a (1 - d/R) I, E += min(s c, c)   where d < R and w > 0
 *   E = clamp(E, 0, 1), stored as trunc(255 E)/255 when quantising
 *
 * then the hardware slots in landblock space with N^ = N/|N| (at most 8, point lights):
 *   h += m (c (I max(0, N^.D/d) / d))   where 0 < d < 1.5 F
 * and C = saturate((E + m A) + h). A non-finite vertex gives NaN. Point lights only: the
 * bench runs it on scenes without directional or spot lights.
 */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

static double clamp01(double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); }

int64_t refbake(int64_t n_cells, const int64_t *vstart, const double *pos, const double *nrm,
                const double *rot, const double *org,
                int64_t n_static, const double *spos, const double *sreach, const double *sint,
                const double *scol,
                int64_t n_hw, const double *hpos, const double *hreach, const double *hint,
                const double *hcol, double m, const double *ambient_term, int quantize, double *out)
{
    double *lx = malloc(sizeof(double) * (size_t)(n_static > 0 ? n_static : 1) * 8);
    if (!lx) return -1;
    double *ly = lx + n_static, *lz = ly + n_static, *rr = lz + n_static, *ii = rr + n_static;
    double *c0 = ii + n_static, *c1 = c0 + n_static, *c2 = c1 + n_static;
    int64_t pairs = 0;
    for (int64_t c = 0; c < n_cells; c++) {
        const double *r = rot + 9 * c, *o = org + 3 * c;
        int64_t v0 = vstart[c], v1 = vstart[c + 1];
        double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (int64_t v = v0; v < v1; v++) {
            const double *p = pos + 3 * v;
            double x = p[0] - o[0], y = p[1] - o[1], z = p[2] - o[2];
            double q[3];
            for (int j = 0; j < 3; j++) q[j] = x * r[0 * 3 + j] + y * r[1 * 3 + j] + z * r[2 * 3 + j];
            if (!(isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]))) continue;
            for (int k = 0; k < 3; k++) {
                if (q[k] < lo[k]) lo[k] = q[k];
                if (q[k] > hi[k]) hi[k] = q[k];
            }
        }
        int64_t kept = 0;
        for (int64_t l = 0; l < n_static; l++) {
            const double *L = spos + 3 * l;
            double x = L[0] - o[0], y = L[1] - o[1], z = L[2] - o[2];
            double q[3], gap2 = 0.0;
            for (int j = 0; j < 3; j++) q[j] = x * r[0 * 3 + j] + y * r[1 * 3 + j] + z * r[2 * 3 + j];
            for (int k = 0; k < 3; k++) {
                double g = lo[k] - q[k];
                if (q[k] - hi[k] > g) g = q[k] - hi[k];
                if (g > 0.0) gap2 += g * g;
            }
            double cull = sreach[l] * (1.0 + 1e-9) + 1e-6;
            if (gap2 < cull * cull) {
                lx[kept] = q[0]; ly[kept] = q[1]; lz[kept] = q[2];
                rr[kept] = sreach[l]; ii[kept] = sint[l];
                c0[kept] = scol[3 * l]; c1[kept] = scol[3 * l + 1]; c2[kept] = scol[3 * l + 2];
                kept++;
            }
        }
        pairs += kept * (v1 - v0);
        for (int64_t v = v0; v < v1; v++) {
            const double *p = pos + 3 * v, *n = nrm + 3 * v;
            double *res = out + 3 * v;
            if (!(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]) && isfinite(n[0]) && isfinite(n[1])
                  && isfinite(n[2]))) {
                res[0] = res[1] = res[2] = NAN;
                continue;
            }
            double x = p[0] - o[0], y = p[1] - o[1], z = p[2] - o[2];
            double px = x * r[0] + y * r[3] + z * r[6];
            double py = x * r[1] + y * r[4] + z * r[7];
            double pz = x * r[2] + y * r[5] + z * r[8];
            double nx = n[0] * r[0] + n[1] * r[3] + n[2] * r[6];
            double ny = n[0] * r[1] + n[1] * r[4] + n[2] * r[7];
            double nz = n[0] * r[2] + n[1] * r[5] + n[2] * r[8];
            double e0 = 0.0, e1 = 0.0, e2 = 0.0;
            for (int64_t l = 0; l < kept; l++) {
                double dx = lx[l] - px, dy = ly[l] - py, dz = lz[l] - pz;
                double ndd = nx * dx + ny * dy + nz * dz;
                double d2 = dx * dx + dy * dy + dz * dz;
                double d = sqrt(d2);
                double w = (0.5 * d + ndd) / 1.5;
                if (d < rr[l] && w > 0.0) {
                    double a = d2 <= 1.0 ? w / d : w / (d2 * d);
                    double s = a * (1.0 - d / rr[l]) * ii[l];
                    double t;
                    t = s * c0[l]; e0 += t < c0[l] ? t : c0[l];
                    t = s * c1[l]; e1 += t < c1[l] ? t : c1[l];
                    t = s * c2[l]; e2 += t < c2[l] ? t : c2[l];
                }
            }
            double e[3] = {clamp01(e0), clamp01(e1), clamp01(e2)};
            if (quantize)
                for (int k = 0; k < 3; k++) e[k] = trunc(255.0 * e[k]) / 255.0;
            double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            double ux = 0.0, uy = 0.0, uz = 0.0;
            if (len != 0.0) { ux = n[0] / len; uy = n[1] / len; uz = n[2] / len; }
            double h[3] = {0.0, 0.0, 0.0};
            for (int64_t l = 0; l < n_hw && len != 0.0; l++) {
                const double *L = hpos + 3 * l;
                double dx = L[0] - p[0], dy = L[1] - p[1], dz = L[2] - p[2];
                double ndd = ux * dx + uy * dy + uz * dz;
                double d = sqrt(dx * dx + dy * dy + dz * dz);
                if (d > 0.0 && d < hreach[l]) {
                    double cosine = ndd / d;
                    double scale = hint[l] * (cosine > 0.0 ? cosine : 0.0) / d;
                    for (int k = 0; k < 3; k++) h[k] += m * (scale * hcol[3 * l + k]);
                }
            }
            for (int k = 0; k < 3; k++) res[k] = clamp01((e[k] + ambient_term[k]) + h[k]);
        }
    }
    free(lx);
    return pairs;
}
