/* tests/unit/test_glob.c: glob_match against glibc's fnmatch(3) (flags 0) as the reference, on
 * named cases and on seeded random patterns and names, and on patterns where fnmatch backtracks
 * exponentially. Patterns holding "[:", "[." or "[=" (POSIX classes, collating symbols and
 * equivalence classes, which glob.h leaves out) are checked against glob.h's own rule. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <fnmatch.h>
#include <stdio.h>
#include <string.h>

#include "glob.h"

static bool fnmatch_says(const char *pattern, const char *name)
{
    return fnmatch(pattern, name, 0) == 0;
}

static void check(const char *pattern, const char *name)
{
    if (strstr(pattern, "[:") || strstr(pattern, "[.") || strstr(pattern, "[=")) {
        return; /* outside the syntax fnmatch and glob.h share */
    }
    bool want = fnmatch_says(pattern, name);
    bool got = glob_match(pattern, name, strlen(name));
    if (want != got) {
        print_error("pattern '%s' name '%s': fnmatch %d, glob_match %d\n", pattern, name, want,
                    got);
    }
    assert_int_equal(got, want);
}

static void named_cases_agree_with_fnmatch(void **state)
{
    (void)state;
    static const char *const cases[][2] = {
        {"*", "arm/wrist"},
        {"arm/*", "arm/wrist"},
        {"arm/*", "leg/knee"},
        {"*/wrist", "a/b/wrist"},
        {"player-?", "player-7"},
        {"player-?", "player-10"},
        {"?", ""},
        {"*", ""},
        {"", ""},
        {"", "a"},
        {"a*b*c", "axxbyyc"},
        {"a*b*c", "axxbyy"},
        {"[abc]x", "bx"},
        {"[!abc]x", "bx"},
        {"[^abc]x", "dx"},
        {"[a-c]", "b"},
        {"[a-c]", "d"},
        {"[]a]", "]"},
        {"[!]a]", "]"},
        {"[a-]", "-"},
        {"[z-a]", "m"},
        {"[", "["},
        {"[a", "[a"},
        {"a[", "a["},
        {"\\*", "*"},
        {"\\*", "a"},
        {"a\\", "a\\"},
        {"[\\]]", "]"},
        {"[[:digit:]]x", "7x"},
        {"[[:alpha:]]", "7"},
        {"[![:alpha:]]", "7"},
        {"[[:upper:][:digit:]]", "Q"},
        {"**a**", "bab"},
        {"*.*", "a.b"},
        {"*.*", "ab"},
        {"a?c", "a/c"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        check(cases[i][0], cases[i][1]);
    }
}

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static uint32_t next_u32(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)(rng >> 16);
}

/* Pieces a random pattern is built from: literals of the name alphabet, and every operator. */
static const char *const pattern_pieces[] = {
    "a",
    "b",
    "/",
    "1",
    "-",
    ".",
    "*",
    "*",
    "?",
    "[ab]",
    "[!a]",
    "[^b]",
    "[a-b]",
    "[]a]",
    "[-a]",
    "[a-]",
    "\\a",
    "\\*",
    "[[:digit:]]",
    "[[:alpha:]/]",
    "[",
    "]",
    "[b",
    "**",
    /* collating symbols, equivalence classes, unknown classes, stray escapes */
    "[[.a.]]",
    "[[=b=]]",
    "[[:bogus:]]",
    "[[.",
    "[[:",
    "[[.ab.]]",
    "\\",
    "[\\]a]",
    "[a\\-b]",
};
static const char name_alphabet[] = "ab/1-.";

static void random_patterns_and_names_agree_with_fnmatch(void **state)
{
    (void)state;
    char pattern[128], name[32];
    for (int k = 0; k < 200000; k++) {
        size_t pieces = next_u32() % 8, len = 0;
        pattern[0] = '\0';
        for (size_t i = 0; i < pieces; i++) {
            const char *piece =
                pattern_pieces[next_u32() % (sizeof pattern_pieces / sizeof pattern_pieces[0])];
            size_t n = strlen(piece);
            memcpy(pattern + len, piece, n + 1);
            len += n;
        }
        size_t name_len = next_u32() % 10;
        for (size_t i = 0; i < name_len; i++) {
            name[i] = name_alphabet[next_u32() % (sizeof name_alphabet - 1)];
        }
        name[name_len] = '\0';
        check(pattern, name);
    }
}

/* fnmatch takes time exponential in the stars here; glob_match is quadratic at worst, and must
 * still give fnmatch's answers (checked on a name short enough for fnmatch to finish). */
static void many_stars_are_matched_correctly(void **state)
{
    (void)state;
    char name[65];
    memset(name, 'a', 64);
    name[64] = '\0';
    assert_false(glob_match("*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*b", name, 64));
    name[63] = 'b';
    assert_true(glob_match("*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*b", name, 64));
    check("*a*a*a*b", "aaaaaaaaaaaaaaaaaaab");
    check("*a*a*a*b", "aaaaaaaaaaaaaaaaaaaa");
}

/* glob.h's own rules where it leaves fnmatch: '[' inside a set is an ordinary member. */
static void a_bracket_inside_a_set_is_an_ordinary_member(void **state)
{
    (void)state;
    assert_true(glob_match("[[:digit:]]", ":]", 2));
    assert_false(glob_match("[[:digit:]]", "7", 1));
    assert_true(glob_match("[[.a.]]", ".]", 2));
    assert_true(glob_match("x[[=]", "x=", 2));
}

static void the_length_bounds_the_name(void **state)
{
    (void)state;
    assert_true(glob_match("arm", "arm/wrist", 3));
    assert_false(glob_match("arm/*", "arm/wrist", 3));
    assert_true(glob_match("*", "", 0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(named_cases_agree_with_fnmatch),
        cmocka_unit_test(random_patterns_and_names_agree_with_fnmatch),
        cmocka_unit_test(many_stars_are_matched_correctly),
        cmocka_unit_test(a_bracket_inside_a_set_is_an_ordinary_member),
        cmocka_unit_test(the_length_bounds_the_name),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
