/* tests/unit/test_msg_fast.c: the request parser's fast path (proto/msg_fast.h) against the
 * reference. The number reader gives strtod's bits on 10^7 random decimal strings (short and
 * 19-digit mantissas, %.17g of random doubles, exact halfway cases); the whole parse agrees with
 * cJSON's, code, detail and every byte of the result (tests/fuzz/msg_fast_diff.h), on the
 * malformed table, the fuzz corpus, and 10^6 generated and mutated requests, most of which take
 * the fast path. Under a sanitizer the random counts are a tenth. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdio.h>

#include "malformed_table.h"
#include "msg_fast.h"
#include "msg_fast_diff.h"
#include "msg_rules.h"

#ifndef FUZZ_CORPUS
#error "FUZZ_CORPUS must name tests/fuzz/corpus"
#endif

#if defined(__SANITIZE_ADDRESS__)
#define SCALE 10
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SCALE 10
#endif
#endif
#ifndef SCALE
#define SCALE 1
#endif

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static uint64_t next_u64(void)
{
    uint64_t x = rng_state; /* xorshift64* */
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    rng_state = x;
    return x * 0x2545F4914F6CDD1Dull;
}

static unsigned below(unsigned n)
{
    return (unsigned)(next_u64() % n);
}

/* ---- The number reader ----------------------------------------------------------------- */

/* Checks one string: if the reader takes it, it takes it whole and gives strtod's bits. Returns
 * whether it took it. */
static bool check_number(const char *s)
{
    double v = 42, ref = strtod(s, NULL);
    size_t n = msg_fast_number(s, strlen(s), &v);
    if (n == 0)
        return false;
    if (n != strlen(s) || memcmp(&v, &ref, sizeof v) != 0) {
        print_error("%s: read %.17g (%zu bytes), strtod %.17g\n", s, v, n, ref);
        fail();
    }
    return true;
}

static void named_numbers_read_as_strtod_does(void **state)
{
    (void)state;
    static const char *const taken[] = {
        "0", "-0", "-0.0", "0e999", "1", "-1", "0.1", "0.5", "1e19", "1e-19", "123.456e-3",
        "0.7071067811865476", "0.70710678118654757", "9007199254740992", "9007199254740993",
        "9007199254740995", "18014398509481985", "4.35", "1E5", "2.5e+3", "99999999999999999",
        "1844674407370955161", "3.141592653589793238",
        /* through strtod itself: more than 19 digits,
         * exponents past 19, overflow */
        "12345678901234567890", "1e20", "1e-20", "1.7976931348623157e308", "4.9e-324", "1e999",
        "-1e-400", "0.0000000000000000000000001", "1.2345678901234567e-05"};
    for (size_t i = 0; i < sizeof taken / sizeof taken[0]; i++)
        assert_true(check_number(taken[i]));
    /* halfway between 2^53 and 2^53 + 2: to even */
    double v;
    assert_int_equal(msg_fast_number("9007199254740993", 16, &v), 16);
    assert_true(v == 9007199254740992.0);
    static const char *const not_numbers[] = {"-",   "+1", ".5",       "1.",  "1e", "1e+",
                                              "NaN", "x1", "Infinity", "-.5", "",   "--1"};
    for (size_t i = 0; i < sizeof not_numbers / sizeof not_numbers[0]; i++)
        assert_int_equal(msg_fast_number(not_numbers[i], strlen(not_numbers[i]), &v), 0);
    assert_int_equal(msg_fast_number("5e-324e0", 8, &v), 6); /* the number, not what follows */
    char long_zero[80];
    memset(long_zero, '0', 70);
    long_zero[1] = '.';
    long_zero[70] = '\0';
    assert_int_equal(msg_fast_number(long_zero, 70, &v), 0); /* 70 bytes: cJSON reads 63 */
}

/* One random decimal string of the kinds above into buf. */
static void random_decimal(char *buf, size_t cap)
{
    switch (below(5)) {
    case 0: { /* %.17g of a double of any magnitude the protocol sees */
        double d = ldexp((double)(next_u64() >> 11), (int)below(80) - 100);
        snprintf(buf, cap, "%.17g", below(2) ? -d : d);
        break;
    }
    case 1: { /* 1..19 digits, a point anywhere, an exponent in -25..25 */
        char digits[20];
        unsigned n = 1 + below(19);
        for (unsigned i = 0; i < n; i++)
            digits[i] = (char)('0' + below(10));
        digits[0] = n > 1 && digits[0] == '0' ? '1' : digits[0];
        unsigned point = below(n + 1);
        int len =
            snprintf(buf, cap, "%s%.*s%s%.*s", below(4) ? "" : "-", (int)(point ? point : 1),
                     point ? digits : "0", point < n ? "." : "", (int)(n - point), digits + point);
        if (below(3) == 0)
            snprintf(buf + len, cap - (size_t)len, "e%d", (int)below(51) - 25);
        break;
    }
    case 2: { /* an exact halfway case: an odd multiple of half an ulp of a 53-bit mantissa */
        uint64_t m = (next_u64() >> 11) | (1ull << 52);
        int shift = (int)below(11);               /* 2m+1 times 2^(shift-1) fits 2^63 */
        uint64_t n = ((2 * m + 1) << shift) >> 1; /* 54 significant bits: halfway when exact */
        snprintf(buf, cap, "%llu", (unsigned long long)n);
        break;
    }
    case 3: /* %.17g of the common ranges: unit components, seconds, metres */
        snprintf(buf, cap, "%.17g", (double)(next_u64() >> 11) * 0x1.0p-53 * (below(2) ? 1 : 3600));
        break;
    default: /* short decimals, as people type them */
        snprintf(buf, cap, "%.*f", (int)below(7), ((double)below(2000000) - 1e6) / 1000.0);
        break;
    }
}

static void ten_million_random_decimals_read_as_strtod_does(void **state)
{
    (void)state;
    char buf[96];
    size_t taken = 0, total = 10000000 / SCALE;
    for (size_t i = 0; i < total; i++) {
        random_decimal(buf, sizeof buf);
        taken += check_number(buf);
    }
    print_message("%zu of %zu read, all bit-identical to strtod\n", taken, total);
    assert_true(taken == total); /* every strict number of at most 63 bytes */
}

/* ---- The eight-byte scanners ------------------------------------------------------------- */

/* Every byte value at every place of a word of otherwise valid bytes, and random words: the hex
 * rule eight at a time says what the byte rule says, and the string scanner stops where the
 * byte loop would. */
static void eight_byte_scanners_agree_with_the_byte_rules(void **state)
{
    (void)state;
    for (int upper = 0; upper < 2; upper++) {
        for (unsigned at = 0; at < 8; at++) {
            for (unsigned c = 0; c < 256; c++) {
                char w[8];
                memcpy(w, "0a9fAF5c", 8);
                w[at] = (char)c;
                uint64_t x;
                memcpy(&x, w, 8);
                bool bytes = true;
                for (int i = 0; i < 8; i++)
                    bytes = bytes && msg_rule_hex(w[i], upper);
                assert_int_equal(msg_rule_hex8(x, upper), bytes);
            }
        }
    }
    static const char pool[] = "0123456789abcdefABCDEFgG\"\\ ~\x7f\x80\xff\x01\x1f";
    for (int i = 0; i < 1000000 / SCALE; i++) {
        char w[17];
        for (int k = 0; k < 16; k++)
            w[k] = pool[below(sizeof pool - 1)];
        w[16] = '"';
        uint64_t x;
        memcpy(&x, w, 8);
        bool bytes = true;
        for (int k = 0; k < 8; k++)
            bytes = bytes && msg_rule_hex(w[k], true);
        assert_int_equal(msg_rule_hex8(x, true), bytes);
        const char *end = w + 1 + below(16), *want = NULL;
        for (const char *q = w; q < end && want == NULL; q++) {
            unsigned char c = (unsigned char)*q;
            if (c == '"')
                want = q;
            else if (c < 0x20 || c > 0x7E || c == '\\')
                break;
        }
        assert_ptr_equal(msg_fast_plain_end(w, end), want);
    }
}

/* ---- The whole parse ------------------------------------------------------------------- */

static struct fast_diff diff;

/* Fails the test unless every path parses the len bytes at buf alike; what names them (NULL: the
 * bytes themselves). Returns the reference's code. */
static enum msg_err agrees(const char *buf, size_t len, const char *what)
{
    enum msg_err code;
    const char *why;
    if (!fast_diff_agrees(&diff, buf, len, MALFORMED_MAX_REQUEST, &code, &why)) {
        if (what != NULL)
            print_error("%s: %s\n", what, why);
        else
            print_error("%.*s: %s\n", (int)len, buf, why);
        fail();
    }
    return code;
}

static void the_malformed_table_parses_the_same(void **state)
{
    (void)state;
    struct table_case *cases = NULL;
    size_t n = load_table(&cases);
    assert_true(n > 100);
    for (size_t i = 0; i < n; i++)
        agrees(cases[i].bytes, cases[i].len, cases[i].label);
    free_table(cases, n);
}

static void the_fuzz_corpus_parses_the_same(void **state)
{
    (void)state;
    DIR *dir = opendir(FUZZ_CORPUS);
    assert_non_null(dir);
    static char buf[70000];
    size_t files = 0;
    for (struct dirent *e; (e = readdir(dir)) != NULL;) {
        if (e->d_name[0] == '.')
            continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", FUZZ_CORPUS, e->d_name);
        FILE *f = fopen(path, "rb");
        assert_non_null(f);
        size_t len = fread(buf, 1, sizeof buf, f);
        fclose(f);
        agrees(buf, len, e->d_name);
        files++;
    }
    closedir(dir);
    assert_true(files > 100);
}

/* A random number in one of the forms clients send, or (unless plain) something that is not quite
 * one. */
static int put_number(char *p, size_t cap, bool plain)
{
    unsigned form = below(9);
    if (plain && form == 5)
        form = 0;
    switch (form) {
    case 0:
        return snprintf(p, cap, "%.17g", ((double)(next_u64() >> 11) * 0x1.0p-53) * 2 - 1);
    case 1:
        return snprintf(p, cap, "%.3f", ((double)below(20000) - 10000) / 1000.0);
    case 2:
        return snprintf(p, cap, "%u", below(100000));
    case 3:
        return snprintf(p, cap, "%.6e", ((double)(next_u64() >> 11) * 0x1.0p-53) * 1e6);
    case 4:
        return snprintf(p, cap, "-0");
    case 5:
        return snprintf(p, cap, "%s",
                        (const char *const[]){"1e999", "01", "1.", ".5", "-", "1e400", "0x10",
                                              "1e-400"}[below(8)]);
    case 6:
        return snprintf(p, cap, "%.17g", (double)(next_u64() >> 11) * 1e3);
    default:
        return snprintf(p, cap, "%.9f", (double)below(1000000) / 7.0);
    }
}

/* One random field of a set or rotate into p (a leading comma included); plain: no escapes,
 * non-ASCII or numbers outside the JSON grammar, so that its request can take the fast path. */
static int put_field(char *p, size_t cap, bool plain)
{
    static const char *const names[] = {"a",        "arm/wrist", "p017/head", "x:y.z-1_2",
                                        "bad name", "",          "ünï",       "a\\\"b"};
    int n = 0;
    switch (below(14)) {
    case 0:
        return snprintf(p, cap, ",\"name\":\"%s\"", names[below(plain ? 6 : 8)]);
    case 1:
    case 2: {
        unsigned k = below(8) ? 4 : below(6);
        n = snprintf(p, cap, ",\"q\":[");
        for (unsigned i = 0; i < k; i++) {
            n += i ? snprintf(p + n, cap - (size_t)n, ",") : 0;
            n += put_number(p + n, cap - (size_t)n, plain);
        }
        return n + snprintf(p + n, cap - (size_t)n, "]");
    }
    case 3:
        n = snprintf(p, cap, ",\"%s\":[", below(2) ? "p" : "dp");
        for (int i = 0; i < 3; i++) {
            n += i ? snprintf(p + n, cap - (size_t)n, ",") : 0;
            n += put_number(p + n, cap - (size_t)n, plain);
        }
        return n + snprintf(p + n, cap - (size_t)n, "]");
    case 4:
        n = snprintf(
            p, cap, ",\"%s\":",
            (const char *const[]){"seq", "t", "tau_ms", "delay_ms", "id", "angle", "hz"}[below(7)]);
        return n + put_number(p + n, cap - (size_t)n, plain);
    case 5:
        return snprintf(p, cap, ",\"%s\":%s",
                        (const char *const[]){"ack", "teleport", "deg"}[below(3)],
                        (const char *const[]){"true", "false", "1", "null"}[below(4)]);
    case 6:
        return snprintf(p, cap, ",\"mode\":\"%s\"",
                        (const char *const[]){"snap", "follow", "interp", "fast"}[below(4)]);
    case 7:
        return snprintf(p, cap, ",\"delay_ms\":%s",
                        (const char *const[]){"\"auto\"", "null", "\"x\"", "[]"}[below(4)]);
    case 8:
        return snprintf(p, cap, ",\"cookie\":\"%016llx\"", (unsigned long long)next_u64());
    case 9:
        return snprintf(p, cap, ",\"frame\":\"%s\"", below(2) ? "local" : "world");
    case 10:
        return snprintf(p, cap, ",\"parent\":%s", below(2) ? "null" : "\"arm/base\"");
    case 11:
        return snprintf(p, cap, ",\"id\":\"r%u\"", below(1000));
    case 12:
        return snprintf(p, cap, ",\"pad\":\"%.*s\"", (int)below(40),
                        "                                        ");
    default:
        return snprintf(p, cap, ",\"axis\":[0,0,1],\"angle\":%u", below(360));
    }
}

/* A set, rotate or delete object: {"op":..,"name":.., fields}. */
static int put_update(char *p, size_t cap, bool item, bool plain)
{
    const char *op = (const char *const[]){"set", "rotate", "delete", "get"}[below(item ? 3 : 4)];
    int n = snprintf(p, cap, "{\"op\":\"%s\",\"name\":\"obj/%02u\"", op, below(100));
    for (unsigned i = below(6); i > 0; i--)
        n += put_field(p + n, cap - (size_t)n, plain);
    return n + snprintf(p + n, cap - (size_t)n, "}");
}

static size_t random_request(char *p, size_t cap)
{
    int n;
    if (below(5) == 0) {
        n = snprintf(p, cap, "{\"op\":\"batch\",\"items\":[");
        for (unsigned i = 1 + below(5), k = 0; k < i; k++) {
            n += k ? snprintf(p + n, cap - (size_t)n, ",") : 0;
            n += put_update(p + n, cap - (size_t)n, true, false);
        }
        n += snprintf(p + n, cap - (size_t)n, "]%s}", below(2) ? ",\"ack\":true" : "");
    } else {
        n = put_update(p, cap, false, false);
    }
    return (size_t)n;
}

/* A byte edit or two: the syntax's own characters, whitespace, a control byte, UTF-8. */
static size_t mutate(char *p, size_t n, size_t cap)
{
    static const char bytes[] = "\"\\{}[],: \t\n0123456789eE.-+tfnul\x01\xC3\xA9\x7F";
    for (unsigned k = 1 + below(3); k > 0 && n > 0; k--) {
        size_t at = below((unsigned)n);
        char c = bytes[below(sizeof bytes - 1)];
        switch (below(3)) {
        case 0:
            p[at] = c;
            break;
        case 1:
            memmove(p + at, p + at + 1, n - at - 1);
            n--;
            break;
        default:
            if (n + 1 < cap) {
                memmove(p + at + 1, p + at, n - at);
                p[at] = c;
                n++;
            }
            break;
        }
    }
    return n;
}

static void a_million_generated_requests_parse_the_same(void **state)
{
    (void)state;
    static char buf[8192];
    size_t total = 1000000 / SCALE, fast = 0, ok = 0;
    cJSON nodes[MSG_FAST_STACK_NODES];
    char text[MSG_FAST_STACK_TEXT];
    struct msg_parse_arena arena = {nodes, text, MSG_FAST_STACK_NODES, MSG_FAST_STACK_TEXT, 0, 0};
    diff.arena = NULL;
    for (size_t i = 0; i < total; i++) {
        size_t n = random_request(buf, sizeof buf);
        if (below(3) == 0)
            n = mutate(buf, n, sizeof buf);
        fast += msg_fast_parse(buf, n, &arena) != NULL;
        ok += agrees(buf, n, NULL) == MSG_OK;
    }
    print_message("%zu requests: %zu through the fast path, %zu valid\n", total, fast, ok);
    assert_true(fast > total / 2 && ok > total / 10); /* both paths, both outcomes exercised */
}

/* Batches of 20 to 300 items, as a game sends a tick of them, through the daemon's kind of arena
 * (sized for the largest datagram): all plain ones take the fast path, and agree. */
static void large_batches_parse_the_same_through_a_large_arena(void **state)
{
    (void)state;
    static char buf[MSG_DATAGRAM_MAX];
    diff.arena = msg_parse_arena_new(MSG_DATAGRAM_MAX);
    assert_non_null(diff.arena);
    size_t total = 2000 / SCALE, fast = 0;
    for (size_t i = 0; i < total; i++) {
        int n = snprintf(buf, sizeof buf, "{\"op\":\"batch\",\"items\":[");
        for (unsigned k = 0, items = 20 + below(281); k < items; k++) {
            n += k ? snprintf(buf + n, sizeof buf - (size_t)n, ",") : 0;
            n += put_update(buf + n, sizeof buf - (size_t)n, true, true);
        }
        n += snprintf(buf + n, sizeof buf - (size_t)n, "],\"ack\":true}");
        size_t len = (size_t)n;
        if (below(4) == 0)
            len = mutate(buf, len, sizeof buf);
        fast += msg_fast_parse(buf, len, diff.arena) != NULL;
        enum msg_err code;
        const char *why;
        if (!fast_diff_agrees(&diff, buf, len, MSG_DATAGRAM_MAX, &code, &why)) {
            print_error("a batch of %zu bytes: %s\n", len, why);
            fail();
        }
    }
    print_message("%zu batches: %zu through the fast path\n", total, fast);
    assert_true(fast > total / 4);
    msg_parse_arena_free(diff.arena);
    diff.arena = NULL;
    msg_parse_arena_free(NULL);
}

/* ---- The typed reader's own requests --------------------------------------------------- */

/* Whether the typed reader alone takes the request (into a zeroed request, as the parser does). */
static bool typed_takes(const char *buf, size_t n)
{
    static struct msg_request req;
    static struct msg_update items[MSG_BATCH_MAX];
    memset(&req, 0, sizeof req);
    req.items = items;
    req.items_cap = MSG_BATCH_MAX;
    return msg_fast_request(buf, n, &req);
}

/* One of the strings given, picked at random. */
#define PICK(...)                                                                                  \
    ((const char *const[]){                                                                        \
        __VA_ARGS__})[below(sizeof((const char *const[]){__VA_ARGS__}) / sizeof(const char *))]

/* A value for key k of the typed reader's: most of the time a valid one, otherwise one just past
 * a rule (a limit, a type, a norm), so that both its accepting and its declining are held to the
 * reference. */
static int put_typed_value(char *p, size_t cap, const char *k)
{
    bool edge = below(12) == 0;
    if (edge && below(4) == 0) /* any type, in place of the right one */
        return snprintf(p, cap, "%s", PICK("null", "true", "7", "\"x\"", "[]", "{}", "[1,2,3,4]"));
    if (strcmp(k, "angle") == 0)
        return !edge ? put_number(p, cap, true) : snprintf(p, cap, "%s", PICK("0", "-0", "1e300"));
    if (strcmp(k, "q") == 0 || strcmp(k, "p") == 0 || strcmp(k, "dp") == 0 ||
        strcmp(k, "axis") == 0) {
        unsigned want = k[0] == 'q' ? 4 : 3, n = edge && below(2) ? below(6) : want;
        int len = snprintf(p, cap, "[");
        for (unsigned i = 0; i < n; i++) {
            len += snprintf(p + len, cap - (size_t)len, "%s", i ? PICK(",", " , ", ",\n") : "");
            len += !edge ? put_number(p + len, cap - (size_t)len, true)
                         : snprintf(p + len, cap - (size_t)len, "%s",
                                    PICK("0", "-0", "1e-9", "9.999e-10", "1e300", "1e999",
                                         "12345678901234567890", "0.70710678118654757"));
        }
        return len + snprintf(p + len, cap - (size_t)len, "]");
    }
    if (strcmp(k, "name") == 0 || strcmp(k, "parent") == 0)
        return snprintf(
            p, cap, "%s",
            !edge ? PICK("\"obj/17\"", "\"arm/wrist\"", "\"x:y.z-1_2\"", "null")
                  : PICK("\"bad name\"", "\"\"",
                         "\"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\"",
                         "\"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\""));
    if (strcmp(k, "seq") == 0 || strcmp(k, "ctr") == 0)
        return snprintf(
            p, cap, "%s",
            !edge ? PICK("1", "17", "3.0", "2e0", "4294967295", "9007199254740991")
                  : PICK("0", "-0", "-1", "1.5", "4294967296", "9007199254740992", "1e10"));
    if (strcmp(k, "t") == 0)
        return put_number(p, cap, true);
    if (strcmp(k, "ack") == 0 || strcmp(k, "teleport") == 0)
        return snprintf(p, cap, "%s",
                        !edge ? PICK("true", "false", "true ") : PICK("null", "1", "tru"));
    if (strcmp(k, "id") == 0)
        return snprintf(p, cap, "%s",
                        !edge ? PICK("17", "-0", "0.1", "1e21", "\"r17\"", "\"\"", "\"a/b\"",
                                     "\"abcdefghijklmnopqrstuvwxyz012345\"")
                              : PICK("\"abcdefghijklmnopqrstuvwxyz0123456\"", "1e999"));
    if (strcmp(k, "cookie") == 0)
        return snprintf(
            p, cap, "%s",
            !edge ? PICK("\"0123456789abcdef\"", "\"0123456789ABCDEF\"",
                         "\"0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\"")
                  : PICK("\"\"", "\"xyz\"",
                         "\"0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef0\""));
    if (strcmp(k, "key") == 0)
        return snprintf(
            p, cap, "%s",
            !edge ? PICK("\"bench\"", "\"a.b-c_d\"", "\"abcdefghijklmnopqrstuvwxyz012345\"")
                  : PICK("\"a b\"", "\"\"", "\"abcdefghijklmnopqrstuvwxyz0123456\""));
    if (strcmp(k, "tag") == 0)
        return snprintf(p, cap, "%s",
                        !edge ? "\"0123456789abcdef0123456789abcdef\""
                              : PICK("\"0123456789ABCDEF0123456789ABCDEF\"",
                                     "\"0123456789abcdef0123456789abcde\""));
    return snprintf(p, cap, "%s", PICK("\"snap\"", "10", "null", "\"local\""));
}

/* An object of the typed reader's members for op (set, rotate, delete, batch or another), each
 * at most once unless repeat, in a random order, with now and then one it does not take. */
static int put_typed_object(char *p, size_t cap, const char *op, bool item)
{
    static const char *const update[] = {"p", "parent", "seq", "t", "teleport"};
    static const char *const envelope[] = {"ack", "id", "cookie", "key", "ctr", "tag"};
    const char *keys[24];
    size_t n = 0;
    keys[n++] = "op";
    if (strcmp(op, "batch") != 0)
        keys[n++] = "name";
    if (strcmp(op, "batch") != 0 && strcmp(op, "delete") != 0) {
        unsigned form = below(10); /* q, axis and angle, none, or a mix the rules refuse */
        if (form < 6 || form == 9)
            keys[n++] = "q";
        if ((form >= 6 && form <= 7) || (form == 9 && below(2)))
            keys[n++] = "axis";
        if ((form >= 6 && form <= 7) || (form == 9 && below(2)))
            keys[n++] = "angle";
        for (size_t i = 0; i < sizeof update / sizeof update[0]; i++)
            if (below(3) == 0)
                keys[n++] = i == 0 && strcmp(op, "rotate") == 0 ? "dp" : update[i];
    }
    if (!item && below(2) == 0)
        for (size_t i = 0; i < 3; i++)
            if (below(2) == 0)
                keys[n++] = envelope[i];
    if (!item && below(3) == 0) {
        keys[n++] = "key";
        keys[n++] = "ctr";
        if (below(8))
            keys[n++] = "tag";
    }
    if (below(12) == 0)
        keys[n++] =
            PICK("mode", "pad", "frame", "name", "q", "op", "items", "deg", "tau_ms", "p", "dp");
    for (size_t i = n - 1; i > 0; i--) { /* any order */
        size_t j = below((unsigned)i + 1);
        const char *t = keys[i];
        keys[i] = keys[j];
        keys[j] = t;
    }
    int len = snprintf(p, cap, "%s", PICK("{", "{ ", "\n{"));
    for (size_t i = 0; i < n; i++) {
        len += snprintf(p + len, cap - (size_t)len, "%s\"%s\"%s", i ? "," : "", keys[i],
                        PICK(":", " : ", ":"));
        if (strcmp(keys[i], "op") == 0)
            len += snprintf(p + len, cap - (size_t)len, "\"%s\"", op);
        else if (strcmp(keys[i], "items") == 0)
            len += snprintf(p + len, cap - (size_t)len, "[]");
        else
            len += put_typed_value(p + len, cap - (size_t)len, keys[i]);
    }
    return len + snprintf(p + len, cap - (size_t)len, "%s", PICK("}", " }", "}\n"));
}

static size_t typed_request(char *p, size_t cap)
{
    if (below(4) != 0)
        return (size_t)put_typed_object(
            p, cap, below(16) ? PICK("set", "rotate") : PICK("delete", "get"), false);
    int n = put_typed_object(p, cap, "batch", false);
    char *items = strstr(p, "\"items\"");
    if (items == NULL) { /* the batch's items, in place of its last '}' */
        char *close = strrchr(p, '}');
        n = (int)(close - p);
        n += snprintf(p + n, cap - (size_t)n, "%s\"items\":[", n > 1 ? "," : "");
        for (unsigned i = 0, k = below(8) ? 1 + below(6) : 0; i < k; i++) {
            n += i ? snprintf(p + n, cap - (size_t)n, ",") : 0;
            n += put_typed_object(
                p + n, cap - (size_t)n,
                below(12) ? PICK("set", "rotate", "delete") : PICK("get", "batch", "list"), true);
        }
        n += snprintf(p + n, cap - (size_t)n, "]}");
    }
    return (size_t)n;
}

static void a_million_typed_requests_parse_the_same(void **state)
{
    (void)state;
    static char buf[8192];
    size_t total = 1000000 / SCALE, typed = 0, ok = 0;
    diff.arena = NULL;
    for (size_t i = 0; i < total; i++) {
        size_t n = typed_request(buf, sizeof buf);
        if (below(6) == 0)
            n = mutate(buf, n, sizeof buf);
        typed += typed_takes(buf, n);
        ok += agrees(buf, n, NULL) == MSG_OK;
    }
    print_message("%zu requests: %zu through the typed reader, %zu valid\n", total, typed, ok);
    assert_true(typed > total / 8 && ok > typed); /* it takes many, and declines valid ones too */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(named_numbers_read_as_strtod_does),
        cmocka_unit_test(ten_million_random_decimals_read_as_strtod_does),
        cmocka_unit_test(eight_byte_scanners_agree_with_the_byte_rules),
        cmocka_unit_test(the_malformed_table_parses_the_same),
        cmocka_unit_test(the_fuzz_corpus_parses_the_same),
        cmocka_unit_test(a_million_generated_requests_parse_the_same),
        cmocka_unit_test(large_batches_parse_the_same_through_a_large_arena),
        cmocka_unit_test(a_million_typed_requests_parse_the_same),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
