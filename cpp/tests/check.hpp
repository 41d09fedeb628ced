#pragma once
// A minimal unit-test harness for the C++ core: TEST_CASE registers a function, CHECK and
// CHECK_NEAR record failures with file and line, and run_all() returns the failure count.
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace check {

struct Case {
    const char* name;
    std::function<void()> body;
};

inline std::vector<Case>& registry() {
    static std::vector<Case> cases;
    return cases;
}
inline int& failures() {
    static int n = 0;
    return n;
}

struct Register {
    Register(const char* name, std::function<void()> body) { registry().push_back({name, std::move(body)}); }
};

inline void fail(const char* file, int line, const std::string& what) {
    ++failures();
    std::fprintf(stderr, "%s:%d: check failed: %s\n", file, line, what.c_str());
}

inline int run_all() {
    int failed_cases = 0;
    for (const Case& c : registry()) {
        const int before = failures();
        try {
            c.body();
        } catch (const std::exception& e) {
            fail(c.name, 0, std::string("unexpected exception: ") + e.what());
        }
        const bool ok = failures() == before;
        failed_cases += ok ? 0 : 1;
        std::printf("%s %s\n", ok ? "[ ok ]" : "[FAIL]", c.name);
    }
    std::printf("%d passed, %d failed\n", static_cast<int>(registry().size()) - failed_cases, failed_cases);
    return failed_cases == 0 ? 0 : 1;
}

}  // namespace check

#define CHECK_CONCAT2(a, b) a##b
#define CHECK_CONCAT(a, b) CHECK_CONCAT2(a, b)
#define TEST_CASE(name)                                                          \
    static void CHECK_CONCAT(test_fn_, __LINE__)();                              \
    static check::Register CHECK_CONCAT(test_reg_, __LINE__)(name, &CHECK_CONCAT(test_fn_, __LINE__)); \
    static void CHECK_CONCAT(test_fn_, __LINE__)()
#define CHECK(cond) \
    do { if (!(cond)) check::fail(__FILE__, __LINE__, #cond); } while (0)
#define CHECK_NEAR(a, b, tol)                                                                   \
    do {                                                                                        \
        const double check_a_ = (a), check_b_ = (b);                                            \
        if (!(std::abs(check_a_ - check_b_) <= (tol)))                                          \
            check::fail(__FILE__, __LINE__, std::string(#a " = ") + std::to_string(check_a_) +  \
                                                " vs " #b " = " + std::to_string(check_b_));    \
    } while (0)
#define CHECK_THROWS(expr)                                  \
    do {                                                    \
        bool check_threw_ = false;                          \
        try { (void)(expr); } catch (const contourlab::Error&) { check_threw_ = true; } \
        if (!check_threw_) check::fail(__FILE__, __LINE__, "expected contourlab::Error from " #expr); \
    } while (0)
