#pragma once
// What a typed error (cdhd/common/errors.hpp) names, for tests that check both the type and
// the field, object or bus an error is about.

#include <string>

namespace cdhd::test_support {

/// The subject of the E that `f` throws; "<nothing thrown>" when it returns. An exception of
/// another type propagates, and the test fails with it.
template <class E, class F>
std::string thrown_subject(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.subject();
  }
  return "<nothing thrown>";
}

}  // namespace cdhd::test_support
