// analysis CLI: placeholder until the module lands.
#include <cstdio>
int main() { std::fprintf(stderr, "error: analysis: not implemented yet\n"); return 2; }
