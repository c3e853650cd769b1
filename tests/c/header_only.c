/*
 * header_only.c: includes an exported header and uses none of it, so that
 * `gcc -std=c89 -pedantic -Wall -Werror` and `g++ -Wall -Werror` prove its unused static
 * functions and constants are marked and that it is valid C89 and C++ on its own
 * (tests/test_export.py). Including it twice checks the include guard.
 */
#include "lighting.h"
#include "lighting.h"

int main(void)
{
    return 0;
}
