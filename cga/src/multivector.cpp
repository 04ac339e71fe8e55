// Table-driven reference products. See multivector.h for the basis and the blade order.
#include "cga/multivector.h"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace cga {

namespace {

// Base vectors in Gaalop's order: e1 e2 e3 einf e0.
constexpr int kVectorCount = 5;
const char* const kVectorNames[kVectorCount] = {"e1", "e2", "e3", "einf", "e0"};

// The blades as lists of base vectors, grade by grade and in lexicographic order inside a grade:
// exactly the order Gaalop enumerates them in.
std::vector<std::vector<int>> makeBladeVectors() {
    std::vector<std::vector<int>> blades;
    for (int g = 0; g <= kVectorCount; ++g) {
        // All g-subsets of {0..4}, lexicographic.
        std::vector<int> idx(static_cast<size_t>(g));
        for (int i = 0; i < g; ++i) idx[static_cast<size_t>(i)] = i;
        while (true) {
            blades.push_back(idx);
            int i = g - 1;
            while (i >= 0 && idx[static_cast<size_t>(i)] == kVectorCount - g + i) --i;
            if (i < 0) break;
            ++idx[static_cast<size_t>(i)];
            for (int j = i + 1; j < g; ++j) idx[static_cast<size_t>(j)] = idx[static_cast<size_t>(j - 1)] + 1;
        }
    }
    return blades;
}

const std::vector<std::vector<int>>& bladeVectors() {
    static const std::vector<std::vector<int>> blades = makeBladeVectors();
    return blades;
}

// --- The orthonormal basis e1 e2 e3 e+ e-, blades as bitmaps (bit i = base vector i). ---

constexpr double kMetric[kVectorCount] = {1, 1, 1, 1, -1};

int popcount(unsigned v) {
    int n = 0;
    for (; v; v &= v - 1) ++n;
    return n;
}

// Sign of reordering the product of bitmap blades a b into canonical order.
double reorderSign(unsigned a, unsigned b) {
    a >>= 1;
    int swaps = 0;
    while (a) {
        swaps += popcount(a & b);
        a >>= 1;
    }
    return (swaps & 1) ? -1.0 : 1.0;
}

using Bitmap = std::array<double, kBladeCount>;  // coefficients indexed by bitmap

// einf = e- + e+, e0 = (e- - e+)/2, e1..e3 themselves.
Bitmap nullVectorInBitmap(int v) {
    Bitmap r{};
    if (v < 3) {
        r[1u << v] = 1.0;
    } else if (v == 3) {  // einf
        r[1u << 3] = 1.0;
        r[1u << 4] = 1.0;
    } else {  // e0
        r[1u << 3] = -0.5;
        r[1u << 4] = 0.5;
    }
    return r;
}

Bitmap outerBitmap(const Bitmap& a, const Bitmap& b) {
    Bitmap r{};
    for (unsigned i = 0; i < kBladeCount; ++i) {
        if (a[i] == 0) continue;
        for (unsigned j = 0; j < kBladeCount; ++j) {
            if (b[j] == 0 || (i & j)) continue;
            r[i ^ j] += reorderSign(i, j) * a[i] * b[j];
        }
    }
    return r;
}

enum class Product { Geometric, Outer, Inner, LeftContraction };

struct Term {
    uint8_t blade;
    double value;
};

struct Tables {
    // Null blade k expanded in the bitmap basis (column k), and the inverse map.
    double toBitmap[kBladeCount][kBladeCount]{};    // [bitmap][blade]
    double fromBitmap[kBladeCount][kBladeCount]{};  // [blade][bitmap]
    // product[p][i * 32 + j]: blade i times blade j as a sparse list of terms.
    std::vector<Term> product[4][kBladeCount * kBladeCount];
};

void invert(double m[kBladeCount][kBladeCount], double inv[kBladeCount][kBladeCount]) {
    double a[kBladeCount][2 * kBladeCount];
    for (int i = 0; i < kBladeCount; ++i)
        for (int j = 0; j < kBladeCount; ++j) {
            a[i][j] = m[i][j];
            a[i][kBladeCount + j] = (i == j) ? 1.0 : 0.0;
        }
    for (int col = 0; col < kBladeCount; ++col) {
        int pivot = col;
        for (int r = col + 1; r < kBladeCount; ++r)
            if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
        if (std::abs(a[pivot][col]) < 1e-12) throw std::logic_error("cga: singular change of basis");
        for (int j = 0; j < 2 * kBladeCount; ++j) std::swap(a[col][j], a[pivot][j]);
        const double d = a[col][col];
        for (int j = 0; j < 2 * kBladeCount; ++j) a[col][j] /= d;
        for (int r = 0; r < kBladeCount; ++r) {
            if (r == col || a[r][col] == 0) continue;
            const double f = a[r][col];
            for (int j = 0; j < 2 * kBladeCount; ++j) a[r][j] -= f * a[col][j];
        }
    }
    for (int i = 0; i < kBladeCount; ++i)
        for (int j = 0; j < kBladeCount; ++j) inv[i][j] = a[i][kBladeCount + j];
}

bool keepTerm(Product p, int ga, int gb, int g) {
    switch (p) {
        case Product::Geometric: return true;
        case Product::Outer: return g == ga + gb;
        case Product::Inner: return ga > 0 && gb > 0 && g == std::abs(ga - gb);
        case Product::LeftContraction: return ga <= gb && g == gb - ga;
    }
    return false;
}

Tables* buildTables() {
    auto* t = new Tables;
    const auto& blades = bladeVectors();
    for (int k = 0; k < kBladeCount; ++k) {
        Bitmap b{};
        b[0] = 1.0;
        for (int v : blades[static_cast<size_t>(k)]) b = outerBitmap(b, nullVectorInBitmap(v));
        for (int m = 0; m < kBladeCount; ++m) t->toBitmap[m][k] = b[static_cast<size_t>(m)];
    }
    invert(t->toBitmap, t->fromBitmap);

    for (int p = 0; p < 4; ++p) {
        for (int i = 0; i < kBladeCount; ++i) {
            for (int j = 0; j < kBladeCount; ++j) {
                const int gi = kBladeGrades[static_cast<size_t>(i)];
                const int gj = kBladeGrades[static_cast<size_t>(j)];
                Bitmap r{};
                for (unsigned a = 0; a < kBladeCount; ++a) {
                    const double ca = t->toBitmap[a][i];
                    if (ca == 0) continue;
                    for (unsigned b = 0; b < kBladeCount; ++b) {
                        const double cb = t->toBitmap[b][j];
                        if (cb == 0) continue;
                        const unsigned common = a & b;
                        if (!keepTerm(static_cast<Product>(p), gi, gj, popcount(a ^ b))) continue;
                        double s = reorderSign(a, b);
                        for (int v = 0; v < kVectorCount; ++v)
                            if (common & (1u << v)) s *= kMetric[v];
                        r[a ^ b] += s * ca * cb;
                    }
                }
                auto& terms = t->product[p][i * kBladeCount + j];
                for (int k = 0; k < kBladeCount; ++k) {
                    double v = 0;
                    for (int m = 0; m < kBladeCount; ++m) v += t->fromBitmap[k][m] * r[static_cast<size_t>(m)];
                    // The entries are small dyadic fractions; drop round-off of the inversion.
                    v = std::round(v * 1024.0) / 1024.0;
                    if (v != 0) terms.push_back({static_cast<uint8_t>(k), v});
                }
            }
        }
    }
    return t;
}

const Tables& tables() {
    static const Tables* t = buildTables();  // built once, never freed: lives for the program
    return *t;
}

Multivector product(Product p, const Multivector& a, const Multivector& b) {
    const auto& table = tables().product[static_cast<int>(p)];
    Multivector r;
    for (int i = 0; i < kBladeCount; ++i) {
        if (a[i] == 0) continue;
        for (int j = 0; j < kBladeCount; ++j) {
            if (b[j] == 0) continue;
            const double ab = a[i] * b[j];
            for (const Term& term : table[i * kBladeCount + j]) r[term.blade] += ab * term.value;
        }
    }
    return r;
}

std::array<const char*, kBladeCount> makeBladeNames() {
    static std::vector<std::string> storage;
    std::array<const char*, kBladeCount> names{};
    const auto& blades = bladeVectors();
    storage.reserve(kBladeCount);
    for (const auto& b : blades) {
        std::string n;
        for (int v : b) n += (n.empty() ? "" : "^") + std::string(kVectorNames[v]);
        storage.push_back(n.empty() ? "1" : n);
    }
    for (int k = 0; k < kBladeCount; ++k) names[static_cast<size_t>(k)] = storage[static_cast<size_t>(k)].c_str();
    return names;
}

std::array<int, kBladeCount> makeBladeGrades() {
    std::array<int, kBladeCount> g{};
    const auto& blades = bladeVectors();
    for (int k = 0; k < kBladeCount; ++k) g[static_cast<size_t>(k)] = static_cast<int>(blades[static_cast<size_t>(k)].size());
    return g;
}

}  // namespace

const std::array<const char*, kBladeCount> kBladeNames = makeBladeNames();
const std::array<int, kBladeCount> kBladeGrades = makeBladeGrades();

int bladeIndex(const std::string& name) {
    for (int k = 0; k < kBladeCount; ++k)
        if (name == kBladeNames[static_cast<size_t>(k)]) return k;
    return -1;
}

Multivector Multivector::scalar(double s) { return blade(0, s); }

Multivector Multivector::blade(int k, double v) {
    Multivector m;
    m[k] = v;
    return m;
}

Multivector Multivector::grade(int g) const {
    Multivector r;
    for (int k = 0; k < kBladeCount; ++k)
        if (kBladeGrades[static_cast<size_t>(k)] == g) r[k] = c[static_cast<size_t>(k)];
    return r;
}

double Multivector::maxAbs() const {
    double m = 0;
    for (double v : c) m = std::max(m, std::abs(v));
    return m;
}

bool Multivector::isFinite() const {
    for (double v : c)
        if (!std::isfinite(v)) return false;
    return true;
}

Multivector operator+(const Multivector& a, const Multivector& b) {
    Multivector r;
    for (int k = 0; k < kBladeCount; ++k) r[k] = a[k] + b[k];
    return r;
}

Multivector operator-(const Multivector& a, const Multivector& b) {
    Multivector r;
    for (int k = 0; k < kBladeCount; ++k) r[k] = a[k] - b[k];
    return r;
}

Multivector operator-(const Multivector& a) { return -1.0 * a; }

Multivector operator*(double s, const Multivector& a) {
    Multivector r;
    for (int k = 0; k < kBladeCount; ++k) r[k] = s * a[k];
    return r;
}

Multivector operator*(const Multivector& a, double s) { return s * a; }

Multivector gp(const Multivector& a, const Multivector& b) { return product(Product::Geometric, a, b); }
Multivector op(const Multivector& a, const Multivector& b) { return product(Product::Outer, a, b); }
Multivector ip(const Multivector& a, const Multivector& b) { return product(Product::Inner, a, b); }
Multivector lcont(const Multivector& a, const Multivector& b) { return product(Product::LeftContraction, a, b); }

Multivector reverse(const Multivector& a) {
    Multivector r;
    for (int k = 0; k < kBladeCount; ++k) {
        const int g = kBladeGrades[static_cast<size_t>(k)];
        r[k] = ((g * (g - 1) / 2) % 2) ? -a[k] : a[k];
    }
    return r;
}

Multivector dual(const Multivector& a) { return gp(a, Multivector::blade(kBladeCount - 1, -1.0)); }
Multivector undual(const Multivector& a) { return gp(a, Multivector::blade(kBladeCount - 1, 1.0)); }

Multivector expSeries(const Multivector& a) {
    int squarings = 0;
    double scale = 1.0;
    while (a.maxAbs() * scale > 0.125) {
        scale *= 0.5;
        ++squarings;
    }
    const Multivector x = scale * a;
    Multivector sum = Multivector::scalar(1.0);
    Multivector term = sum;
    for (int n = 1; n <= 24; ++n) {
        term = (1.0 / n) * gp(term, x);
        sum = sum + term;
    }
    for (int i = 0; i < squarings; ++i) sum = gp(sum, sum);
    return sum;
}

}  // namespace cga
