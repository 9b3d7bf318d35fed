// A minimal test harness: named cases, checks that count, a closing "N passed, N failed".
#pragma once

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace check {

struct Counts {
    int passed = 0;
    int failed = 0;
};

inline Counts& counts() {
    static Counts c;
    return c;
}

inline bool& case_failed() {
    static bool f = false;
    return f;
}

inline void fail(const char* file, int line, const std::string& what) {
    std::printf("  FAIL %s:%d: %s\n", file, line, what.c_str());
    case_failed() = true;
}

inline bool close(double a, double b, double rel, double abs_floor) {
    return std::isfinite(a) && std::isfinite(b) && std::fabs(a - b) <= rel * std::fmax(std::fabs(a), std::fabs(b)) + abs_floor;
}

inline int run(const std::vector<std::pair<const char*, std::function<void()>>>& cases) {
    for (const auto& c : cases) {
        case_failed() = false;
        c.second();
        if (case_failed()) {
            counts().failed++;
            std::printf("[FAIL] %s\n", c.first);
        } else {
            counts().passed++;
            std::printf("[ ok ] %s\n", c.first);
        }
        std::fflush(stdout);
    }
    std::printf("%d passed, %d failed\n", counts().passed, counts().failed);
    return counts().failed == 0 ? 0 : 1;
}

}  // namespace check

#define CHECK(cond)                                                     \
    do {                                                                \
        if (!(cond)) check::fail(__FILE__, __LINE__, "CHECK(" #cond ")"); \
    } while (0)

#define CHECK_CLOSE(a, b, rel, abs_floor)                                                   \
    do {                                                                                    \
        double va_ = (a), vb_ = (b);                                                        \
        if (!check::close(va_, vb_, rel, abs_floor)) {                                      \
            char buf_[256];                                                                 \
            std::snprintf(buf_, sizeof buf_, "%s = %.17g vs %s = %.17g", #a, va_, #b, vb_); \
            check::fail(__FILE__, __LINE__, buf_);                                          \
        }                                                                                   \
    } while (0)

#define CHECK_OK(call)                                                                                           \
    do {                                                                                                         \
        FbrmsStatus st_ = (call);                                                                                \
        if (st_ != FBRMS_STATUS_OK)                                                                              \
            check::fail(__FILE__, __LINE__, std::string(#call " -> ") + fbrms_status_name(st_) + ": " + fbrms_last_error_message()); \
    } while (0)
