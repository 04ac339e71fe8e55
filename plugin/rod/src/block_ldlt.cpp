// The Newton step's sparse LDL^T over node blocks (block_ldlt.h): a left-looking factorisation,
//   D_j = A_jj - sum_k L_jk D_k L_jk^T,   L_ij = (A_ij - sum_k L_ik D_k L_jk^T) D_j^-1   (i > j),
// over the columns k < j with a block in row j, in the pattern of L found by the symbolic
// factorisation (the elimination tree of the blocks).
#include "block_ldlt.h"

#include <algorithm>
#include <cmath>

namespace cgarods::detail {

bool BlockLdlt::analyse(const Eigen::SparseMatrix<double>& A) {
    if (A.rows() != A.cols() || A.rows() % 3 != 0) return false;
    m_blocks = static_cast<int>(A.rows() / 3);
    const size_t nb = static_cast<size_t>(m_blocks);

    // A's blocks on and below the diagonal and their entries' places (A is column-major).
    std::vector<std::vector<std::pair<int, std::array<int, 9>>>> lower(nb);
    for (Eigen::Index c = 0; c < A.outerSize(); ++c)
        for (Eigen::SparseMatrix<double>::InnerIterator it(A, c); it; ++it) {
            const int bi = static_cast<int>(it.row() / 3), bj = static_cast<int>(c / 3);
            if (bi < bj) continue;
            auto& column = lower[static_cast<size_t>(bj)];
            auto block = std::find_if(column.begin(), column.end(), [bi](const auto& b) { return b.first == bi; });
            if (block == column.end()) {
                column.push_back({bi, {}});
                column.back().second.fill(-1);
                block = column.end() - 1;
            }
            block->second[static_cast<size_t>(3 * (it.row() % 3) + c % 3)] = static_cast<int>(&it.value() - A.valuePtr());
        }
    m_aStart.assign(1, 0);
    m_aRow.clear();
    m_aEntries.clear();
    for (auto& column : lower) {
        std::sort(column.begin(), column.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (const auto& [row, entries] : column) {
            m_aRow.push_back(row);
            m_aEntries.push_back(entries);
        }
        m_aStart.push_back(static_cast<int>(m_aRow.size()));
    }

    // L's pattern: column j's rows are A's below j and those of the columns whose parent in the
    // elimination tree (their first row) is j, below j.
    std::vector<std::vector<int>> rows(nb), children(nb);
    std::vector<int> mark(nb, -1);
    for (size_t j = 0; j < nb; ++j) {
        auto add = [&](int i) {
            if (i > static_cast<int>(j) && mark[static_cast<size_t>(i)] != static_cast<int>(j)) {
                mark[static_cast<size_t>(i)] = static_cast<int>(j);
                rows[j].push_back(i);
            }
        };
        for (const auto& block : lower[j]) add(block.first);
        for (int child : children[j])
            for (int i : rows[static_cast<size_t>(child)]) add(i);
        std::sort(rows[j].begin(), rows[j].end());
        if (!rows[j].empty()) children[static_cast<size_t>(rows[j].front())].push_back(static_cast<int>(j));
    }
    m_columnStart.assign(1, 0);
    m_rows.clear();
    for (const auto& column : rows) {
        m_rows.insert(m_rows.end(), column.begin(), column.end());
        m_columnStart.push_back(static_cast<int>(m_rows.size()));
    }
    // The same by row, for the left-looking updates.
    std::vector<std::vector<std::pair<int, int>>> byRow(nb);
    for (int k = 0; k < m_blocks; ++k)
        for (int q = m_columnStart[static_cast<size_t>(k)]; q < m_columnStart[static_cast<size_t>(k) + 1]; ++q)
            byRow[static_cast<size_t>(m_rows[static_cast<size_t>(q)])].push_back({k, q});
    m_rowStart.assign(1, 0);
    m_rowColumn.clear();
    m_rowBlock.clear();
    for (const auto& row : byRow) {
        for (const auto& [k, q] : row) {
            m_rowColumn.push_back(k);
            m_rowBlock.push_back(q);
        }
        m_rowStart.push_back(static_cast<int>(m_rowColumn.size()));
    }
    m_L.resize(m_rows.size());
    m_D.resize(nb);
    m_Dinverse.resize(nb);
    m_work.assign(nb, Mat3::Zero());
    return true;
}

// A refusal leaves work blocks behind (the refused column's rows). The next factorisation needs no
// clearing: a block row first comes up in the column of L where A has its block (the first
// column of a row's structure is a leaf of its row subtree), and scattering A there overwrites it.
bool BlockLdlt::factorise(const Eigen::SparseMatrix<double>& A) {
    const double* values = A.valuePtr();
    for (int j = 0; j < m_blocks; ++j) {
        const size_t jj = static_cast<size_t>(j);
        for (int a = m_aStart[jj]; a < m_aStart[jj + 1]; ++a) {
            const std::array<int, 9>& at = m_aEntries[static_cast<size_t>(a)];
            Mat3& W = m_work[static_cast<size_t>(m_aRow[static_cast<size_t>(a)])];
            for (int e = 0; e < 9; ++e) W(e / 3, e % 3) = at[static_cast<size_t>(e)] >= 0 ? values[at[static_cast<size_t>(e)]] : 0.0;
        }
        // W_i -= L_ik (D_k L_jk^T) for every row i >= j of each column k with a block in row j.
        for (int r = m_rowStart[jj]; r < m_rowStart[jj + 1]; ++r) {
            const size_t k = static_cast<size_t>(m_rowColumn[static_cast<size_t>(r)]);
            const int p = m_rowBlock[static_cast<size_t>(r)];
            const Mat3 T = m_D[k] * m_L[static_cast<size_t>(p)].transpose();
            for (int q = p; q < m_columnStart[k + 1]; ++q)
                m_work[static_cast<size_t>(m_rows[static_cast<size_t>(q)])].noalias() -= m_L[static_cast<size_t>(q)] * T;
        }
        const Mat3 D = 0.5 * (m_work[jj] + m_work[jj].transpose());
        m_work[jj].setZero();
        Mat3 inverse;
        double determinant = 0;
        bool invertible = false;
        D.computeInverseAndDetWithCheck(inverse, determinant, invertible, 0.0);
        if (!invertible || !inverse.allFinite() || !(std::abs(determinant) > 1e-300)) return false;
        m_D[jj] = D;
        m_Dinverse[jj] = inverse;
        for (int q = m_columnStart[jj]; q < m_columnStart[jj + 1]; ++q) {
            Mat3& W = m_work[static_cast<size_t>(m_rows[static_cast<size_t>(q)])];
            m_L[static_cast<size_t>(q)] = W * inverse;
            W.setZero();
            if (!m_L[static_cast<size_t>(q)].allFinite()) return false;
        }
    }
    return true;
}

// The solves by hand over the blocks (column-major 3 x 3: L(r, c) = l[r + 3 c]): Eigen's
// fixed-size products through Ref's runtime strides were a sixth of the 32 cables' instructions.
void BlockLdlt::forwardInPlace(Eigen::Ref<Eigen::MatrixXd> X) const {
    for (Eigen::Index c = 0; c < X.cols(); ++c) {
        double* x = X.col(c).data();
        for (int j = 0; j < m_blocks; ++j) {
            const double y0 = x[3 * j], y1 = x[3 * j + 1], y2 = x[3 * j + 2];
            // A body's columns A_rb are zero but at its couplings' nodes (and their ancestors).
            if (y0 == 0 && y1 == 0 && y2 == 0) continue;
            for (int q = m_columnStart[static_cast<size_t>(j)]; q < m_columnStart[static_cast<size_t>(j) + 1]; ++q) {
                const double* l = m_L[static_cast<size_t>(q)].data();
                double* t = x + 3 * m_rows[static_cast<size_t>(q)];
                t[0] -= l[0] * y0 + l[3] * y1 + l[6] * y2;
                t[1] -= l[1] * y0 + l[4] * y1 + l[7] * y2;
                t[2] -= l[2] * y0 + l[5] * y1 + l[8] * y2;
            }
        }
    }
}

void BlockLdlt::diagonalInPlace(Eigen::Ref<Eigen::MatrixXd> X) const {
    for (Eigen::Index c = 0; c < X.cols(); ++c) {
        double* x = X.col(c).data();
        for (int j = 0; j < m_blocks; ++j) {
            const double* d = m_Dinverse[static_cast<size_t>(j)].data();
            const double y0 = x[3 * j], y1 = x[3 * j + 1], y2 = x[3 * j + 2];
            x[3 * j] = d[0] * y0 + d[3] * y1 + d[6] * y2;
            x[3 * j + 1] = d[1] * y0 + d[4] * y1 + d[7] * y2;
            x[3 * j + 2] = d[2] * y0 + d[5] * y1 + d[8] * y2;
        }
    }
}

void BlockLdlt::backwardInPlace(Eigen::Ref<Eigen::VectorXd> X) const {
    double* x = X.data();
    for (int j = m_blocks - 1; j >= 0; --j) {
        double y0 = x[3 * j], y1 = x[3 * j + 1], y2 = x[3 * j + 2];
        for (int q = m_columnStart[static_cast<size_t>(j)]; q < m_columnStart[static_cast<size_t>(j) + 1]; ++q) {
            const double* l = m_L[static_cast<size_t>(q)].data();
            const double* t = x + 3 * m_rows[static_cast<size_t>(q)];
            y0 -= l[0] * t[0] + l[1] * t[1] + l[2] * t[2];
            y1 -= l[3] * t[0] + l[4] * t[1] + l[5] * t[2];
            y2 -= l[6] * t[0] + l[7] * t[1] + l[8] * t[2];
        }
        x[3 * j] = y0;
        x[3 * j + 1] = y1;
        x[3 * j + 2] = y2;
    }
}

Eigen::VectorXd BlockLdlt::solve(const Eigen::VectorXd& b) const {
    Eigen::VectorXd x = b;
    forwardInPlace(x);
    diagonalInPlace(x);
    backwardInPlace(x);
    return x;
}

}  // namespace cgarods::detail
