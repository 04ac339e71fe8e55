// cgarods_stress: runs the stress suite (stress_cases.h) and prints its table in Markdown, then
// the measured critical step of each explicit integrator against the prediction.
//
//   cgarods_stress [--short] [--family NAME]... [--case NAME]... [--csv FILE] [--bisect-steps N] [--no-bisect]
//
// Exit codes: 0 every case passed, 1 some case broke the invariant or missed its expected
// outcome, 2 bad input.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "stress_cases.h"

using namespace cgarods::stress;

int main(int argc, char** argv) {
    CLI::App app{"cgarods stress suite: numerical stability of rods at and past their limits"};
    bool shortRun = false, noBisect = false;
    std::vector<std::string> families, names;
    std::string csv;
    int bisectSteps = 2000;
    app.add_flag("--short", shortRun, "the ctest variant's lengths (seconds, not minutes)");
    app.add_option("--family", families, "only these families (dt, E, nu, impact, spin, long, inverted, game)");
    app.add_option("--case", names, "only these cases (their names, as the table has them)");
    app.add_option("--csv", csv, "also write the table as CSV to this file");
    app.add_option("--bisect-steps", bisectSteps, "steps a factor must run undetected to count as stable")
        ->check(CLI::Range(10, 10000000));
    app.add_flag("--no-bisect", noBisect, "skip the critical-factor bisection");
    CLI11_PARSE(app, argc, argv);

    const auto start = std::chrono::steady_clock::now();
    std::vector<CaseResult> results;
    for (const StressCase& c : stressSuite(shortRun ? SuiteLength::Short : SuiteLength::Full)) {
        if (!families.empty() && std::find(families.begin(), families.end(), familyOf(c)) == families.end()) continue;
        if (!names.empty() && std::find(names.begin(), names.end(), c.name) == names.end()) continue;
        results.push_back(runCase(c));
        const CaseResult& r = results.back();
        std::fprintf(stderr, "%-36s %-8s %s (%.2f s)\n", r.name.c_str(), toString(r.outcome), r.passed() ? "ok" : "FAIL",
                     r.seconds);
    }
    std::printf("%s\n", markdownTable(results).c_str());

    bool ok = true;
    int failed = 0;
    for (const CaseResult& r : results)
        if (!r.passed()) ++failed, ok = false;
    std::printf("%zu cases, %d failed\n", results.size(), failed);

    const bool bisect = !noBisect && (families.empty() || std::find(families.begin(), families.end(), "dt") != families.end());
    if (bisect) {
        // The largest factor of Rod::criticalTimeStep() that runs bisectSteps steps undetected.
        std::printf("\nmeasured critical dt / predicted (dt family's cantilever, %d steps, bisection to 1e-4):\n\n",
                    bisectSteps);
        std::printf("| integrator | damping ratio | predicted dt_crit | measured critical dt / predicted | first detected |\n");
        std::printf("|---|---|---|---|---|\n");
        for (cgarods::Integrator integrator : {cgarods::Integrator::ExplicitIC, cgarods::Integrator::VerletIC})
            for (double zeta : {0.0, 0.05}) {
                try {
                    const CriticalFactor c = measureCriticalFactor(integrator, zeta, bisectSteps, 1e-4);
                    std::printf("| %s | %.2f | %.4g s | %.5f | %.5f |\n", toString(integrator), zeta, c.predictedStep,
                                c.measured, c.unstable);
                } catch (const std::exception& e) {
                    std::printf("| %s | %.2f | — | FAIL: %s | — |\n", toString(integrator), zeta, e.what());
                    ok = false;
                }
            }
    }
    std::printf("\nwall time %.1f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());

    if (!csv.empty()) {
        std::ofstream out(csv);
        out << csvTable(results);
        if (!out) {
            std::fprintf(stderr, "cannot write %s\n", csv.c_str());
            return 2;
        }
    }
    return ok ? 0 : 1;
}
