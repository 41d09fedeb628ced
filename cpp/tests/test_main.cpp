// Runs every TEST_CASE linked into this executable.
#include "check.hpp"

int main() { return check::run_all(); }
