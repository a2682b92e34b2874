// The full hard-case matrix of issue 4 (label `slow`: bash scripts/test.sh -L slow).
#include "../solver/hard_cases.hpp"

namespace nlrheo {
namespace {
class HardCasesFull : public ::testing::TestWithParam<test::HardCase> {};
TEST_P(HardCasesFull, EndFlowingStaticOrClearError) { test::run_hard_case(GetParam()); }
INSTANTIATE_TEST_SUITE_P(FullMatrix, HardCasesFull, ::testing::ValuesIn(test::hard_matrix(true)),
                         test::HardCaseName{});
}  // namespace
}  // namespace nlrheo
