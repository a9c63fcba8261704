/* tests/unit/test_glob.c: glob_match against glibc's fnmatch(3) (flags 0) as the reference, on
 * named cases and on seeded random patterns and names, and on patterns where fnmatch backtracks
 * exponentially; and the compiled matcher (glob_compile, glob_run, glob_set) against glob_match
 * on every one of those cases whose name is made of name bytes, on long names and at the element
 * limit. Patterns holding "[:", "[." or "[=" (POSIX classes, collating symbols and equivalence
 * classes, which glob.h leaves out) are checked against glob.h's own rule. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <fnmatch.h>
#include <stdio.h>
#include <string.h>

#include "glob.h"
#include "msg.h"

static bool fnmatch_says(const char *pattern, const char *name)
{
    return fnmatch(pattern, name, 0) == 0;
}

/* True if every byte of name may appear in an object name (the empty name too): the domain on
 * which glob_run must agree with glob_match. */
static bool name_bytes_only(const char *name)
{
    return name[0] == '\0' || msg_name_valid(name, strlen(name));
}

/* The compiled matcher agrees with the reference on this case (when it is in its domain). */
static void check_compiled(const char *pattern, const char *name)
{
    struct glob_prog g;
    if (!name_bytes_only(name) || glob_compile(&g, pattern) != 0) {
        return;
    }
    bool want = glob_match(pattern, name, strlen(name));
    bool got = glob_run(&g, name, strlen(name));
    if (want != got) {
        print_error("pattern '%s' name '%s': glob_match %d, glob_run %d\n", pattern, name, want,
                    got);
    }
    assert_int_equal(got, want);
}

static void check(const char *pattern, const char *name)
{
    check_compiled(pattern, name);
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

/* Names of every length up to the longest, against globs at the element limit. */
static void compiled_globs_hold_up_to_sixty_four_elements(void **state)
{
    (void)state;
    char pattern[200], name[MSG_NAME_MAX + 1];
    memset(pattern, '?', 64);
    pattern[64] = '\0';
    assert_int_equal(glob_elements(pattern), 64);
    struct glob_prog g;
    assert_int_equal(glob_compile(&g, pattern), 0);
    for (size_t n = 0; n <= MSG_NAME_MAX; n++) {
        memset(name, 'a' + (int)(n % 26), n);
        name[n] = '\0';
        assert_int_equal(glob_run(&g, name, n), n == 64);
        assert_int_equal(glob_match(pattern, name, n), n == 64);
    }
    pattern[64] = 'x';
    pattern[65] = '\0';
    assert_int_equal(glob_elements(pattern), 65);
    assert_int_equal(glob_compile(&g, pattern), -1);
    /* Stars do not count; sets and escapes count once each. */
    assert_int_equal(glob_elements("***[abc]\\*x?*"), 4);
    strcpy(pattern, "*");
    for (int i = 0; i < 64; i++)
        strcat(pattern, "a");
    strcat(pattern, "*");
    assert_int_equal(glob_compile(&g, pattern), 0);
    memset(name, 'a', 64);
    assert_true(glob_run(&g, name, 64));
    name[10] = 'b';
    assert_false(glob_run(&g, name, 64));
}

/* The patterns a hostile peer would send (many stars, long sets, every class) give the
 * reference's answers on long names: the compiled form's cost does not depend on them. */
static void hostile_patterns_agree_on_long_names(void **state)
{
    (void)state;
    static const char *const patterns[] = {
        "*[bbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbb]c",
        "*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*a*b",
        "*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*[!a]*z",
        "*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?",
        "[A-Za-z0-9_.:/-]*[A-Za-z0-9_.:/-]*[A-Za-z0-9_.:/-]",
        "*/*/*/*/*/*/*/*/*",
    };
    uint64_t seed = 20261215;
    char name[MSG_NAME_MAX + 1];
    static const char alphabet[] = "aaaaaabc/z0.:-_XYZ";
    for (int k = 0; k < 20000; k++) {
        size_t n = 1 + (size_t)((seed = seed * 6364136223846793005ull + 1) >> 33) % MSG_NAME_MAX;
        for (size_t i = 0; i < n; i++)
            name[i] = alphabet[((seed = seed * 6364136223846793005ull + 1) >> 33) %
                               (sizeof alphabet - 1)];
        name[n] = '\0';
        for (size_t p = 0; p < sizeof patterns / sizeof patterns[0]; p++)
            check_compiled(patterns[p], name);
    }
}

static void a_set_matches_the_union_and_stars_match_everything(void **state)
{
    (void)state;
    struct glob_prog storage[3];
    struct glob_set set;
    const char *const two[] = {"arm/*", "player-?"};
    assert_int_equal(glob_set_compile(&set, storage, two, 2), 0);
    assert_false(set.all);
    assert_true(glob_set_run(&set, "arm/wrist", 9));
    assert_true(glob_set_run(&set, "player-7", 8));
    assert_false(glob_set_run(&set, "player-10", 9));
    const char *const stars[] = {"x", "**"};
    assert_int_equal(glob_set_compile(&set, storage, stars, 2), 0);
    assert_true(set.all);
    assert_true(glob_set_run(&set, "anything", 8));
    assert_int_equal(glob_set_compile(&set, storage, NULL, 0), 0); /* no filter: all */
    assert_true(glob_set_run(&set, "a", 1));
    const char *const bad[] = {"ok", "a\\"}; /* a trailing backslash matches nothing */
    assert_int_equal(glob_set_compile(&set, storage, bad, 2), 0);
    assert_false(glob_set_run(&set, "a\\", 2));
    assert_true(glob_set_run(&set, "ok", 2));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(compiled_globs_hold_up_to_sixty_four_elements),
        cmocka_unit_test(hostile_patterns_agree_on_long_names),
        cmocka_unit_test(a_set_matches_the_union_and_stars_match_everything),
        cmocka_unit_test(named_cases_agree_with_fnmatch),
        cmocka_unit_test(random_patterns_and_names_agree_with_fnmatch),
        cmocka_unit_test(many_stars_are_matched_correctly),
        cmocka_unit_test(a_bracket_inside_a_set_is_an_ordinary_member),
        cmocka_unit_test(the_length_bounds_the_name),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
