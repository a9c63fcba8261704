/* tests/unit/daemon/test_config.c: orientd's flag parsing: defaults, every flag, the
 * limits of each range and one past them, usage errors as one line. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config.h"

/* Parses a NULL-terminated list of arguments; *err_lines gets the lines written to err. */
static enum config_result parse(struct config *cfg, int *err_lines, const char *first, ...)
{
    char *argv[64];
    int argc = 0;
    argv[argc++] = (char *)"orientd";
    va_list ap;
    va_start(ap, first);
    for (const char *a = first; a != NULL && argc < 63; a = va_arg(ap, const char *)) {
        argv[argc++] = (char *)a;
    }
    va_end(ap);
    argv[argc] = NULL;
    FILE *out = tmpfile(), *err = tmpfile();
    enum config_result r = config_parse(cfg, argc, argv, out, err);
    rewind(err);
    int lines = 0, ch;
    while ((ch = fgetc(err)) != EOF) {
        lines += ch == '\n';
    }
    if (err_lines) {
        *err_lines = lines;
    }
    fclose(out);
    fclose(err);
    return r;
}

static void defaults_are_those_of_the_readme(void **state)
{
    (void)state;
    struct config c;
    assert_int_equal(parse(&c, NULL, NULL), CONFIG_RUN);
    assert_string_equal(c.bind, "127.0.0.1");
    assert_int_equal(c.port, 47800);
    assert_int_equal(c.tick_hz, 60);
    assert_int_equal(c.mode, MSG_MODE_FOLLOW);
    assert_true(c.smoothing_ms == 100 && c.max_dps == 0 && c.settle_rad == 1e-6);
    assert_true(c.interp_delay_ms == 100 && c.max_extrapolate_ms == 0);
    assert_false(c.interp_delay_auto);
    assert_true(c.interp_auto_k == 1 && c.interp_auto_c == 1 && c.interp_auto_margin_ms == 2);
    assert_true(c.interp_auto_min_ms == 5 && c.interp_auto_max_ms == 500);
    assert_int_equal(c.max_objects, 65536);
    assert_true(c.object_ttl_s == 0 && c.sub_timeout_s == 10 && c.keyframe_ms == 1000);
    assert_int_equal(c.max_subscribers, 1024);
    assert_true(c.rate_limit == 10000);
    assert_int_equal(c.max_request, 65507);
    assert_int_equal(c.payload_size, 1200);
    assert_int_equal(c.log_level, LOG_INFO);
    assert_int_equal(c.http_port, 0); /* off: no TCP port opens unless asked */
    assert_false(c.http_auto);
    assert_string_equal(c.http_origin, "");
    assert_int_equal(c.max_ws, 64);
    assert_int_equal(c.ws_queue, 8u << 20);
    assert_true(c.ws_idle_s == 60);
}

/* --http-port: a port, 0 or off (off), or auto (a free port); nothing else. */
static void the_http_port_is_a_port_off_or_auto(void **state)
{
    (void)state;
    struct config c;
    int lines;
    char text[32];
    size_t flag = 0;
    while (strcmp(config_flag_name(flag), "http-port") != 0)
        flag++;
    assert_int_equal(parse(&c, &lines, "--http-port", "auto", NULL), CONFIG_RUN);
    assert_true(c.http_auto && c.http_port == 0);
    assert_true(config_flag_value(&c, flag, text, sizeof text));
    assert_string_equal(text, "auto");
    assert_int_equal(parse(&c, &lines, "--http-port", "auto", "--http-port", "off", NULL),
                     CONFIG_RUN);
    assert_true(!c.http_auto && c.http_port == 0);
    assert_true(config_flag_value(&c, flag, text, sizeof text));
    assert_string_equal(text, "off");
    assert_int_equal(parse(&c, &lines, "--http-port", "0", NULL), CONFIG_RUN);
    assert_true(!c.http_auto && c.http_port == 0);
    assert_int_equal(parse(&c, &lines, "--http-port", "65535", NULL), CONFIG_RUN);
    assert_int_equal(c.http_port, 65535);
    static const char *const bad[] = {"65536", "-1", "Auto", "", "80x"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(parse(&c, &lines, "--http-port", bad[i], NULL), CONFIG_USAGE);
        assert_int_equal(lines, 1);
    }
    assert_int_equal(parse(&c, &lines, "--http-origin", "http://a b", NULL), CONFIG_USAGE);
    assert_int_equal(parse(&c, &lines, "--max-ws", "65536", NULL), CONFIG_USAGE);
}

/* --nats takes nats:// and tls:// URLs without credentials (the stats reply lists the settings);
 * --federation a NATS bucket name. Off by default; the federation is "orient". */
static void nats_urls_and_the_federation_name_are_checked(void **state)
{
    (void)state;
    struct config c;
    int lines;
    config_defaults(&c);
    assert_string_equal(c.nats, "");
    assert_string_equal(c.federation, "orient");
    assert_int_equal(c.nats_buffer, 8u << 20);
    assert_int_equal(c.nats_replicas, 1);
    assert_int_equal(parse(&c, &lines, "--nats", "nats://127.0.0.1:4222", NULL), CONFIG_RUN);
    assert_string_equal(c.nats, "nats://127.0.0.1:4222");
    static const char *const bad_urls[] = {
        "127.0.0.1:4222",     "http://h:1",         "nats://", "nats://a,", "nats://u:p@h:4222",
        "nats://a, nats://b", "nats://a,,nats://b", ""};
    for (size_t i = 0; i < sizeof bad_urls / sizeof bad_urls[0]; i++) {
        assert_int_equal(parse(&c, &lines, "--nats", bad_urls[i], NULL), CONFIG_USAGE);
        assert_int_equal(lines, 1);
    }
    static const char *const bad_names[] = {"",
                                            "a.b",
                                            "a b",
                                            "a*",
                                            "a>",
                                            "x123456789012345678901234567890123456789012345678"
                                            "9012345678901234"}; /* 65 */
    for (size_t i = 0; i < sizeof bad_names / sizeof bad_names[0]; i++)
        assert_int_equal(parse(&c, &lines, "--federation", bad_names[i], NULL), CONFIG_USAGE);
    assert_int_equal(parse(&c, &lines, "--nats-replicas", "6", NULL), CONFIG_USAGE);
    assert_int_equal(parse(&c, &lines, "--nats-buffer", "65535", NULL), CONFIG_USAGE);
}

static void every_flag_sets_its_field(void **state)
{
    (void)state;
    static const char *const args[][2] = {
        {"--bind", "::1"},
        {"--port", "0"},
        {"--tick-hz", "1000"},
        {"--mode", "interp"},
        {"--smoothing-ms", "50"},
        {"--max-dps", "90"},
        {"--settle-rad", "0.001"},
        {"--max-mps", "2.5"},
        {"--settle-m", "0.01"},
        {"--interp-delay-ms", "20"},
        {"--interp-auto-k", "1.5"},
        {"--interp-auto-c", "2"},
        {"--interp-auto-margin-ms", "3"},
        {"--interp-auto-min-ms", "8"},
        {"--interp-auto-max-ms", "250"},
        {"--max-extrapolate-ms", "30"},
        {"--max-objects", "3"},
        {"--object-ttl", "2.5"},
        {"--sub-timeout", "4"},
        {"--max-subscribers", "5"},
        {"--keyframe-ms", "0"},
        {"--rate-limit", "0"},
        {"--tap-rate", "50"},
        {"--max-sources", "99"},
        {"--max-request", "8192"},
        {"--payload-size", "1024"},
        {"--rcvbuf", "0"},
        {"--log-level", "debug"},
        {"--keys", "/etc/orientd/keys"},
        {"--anonymous", "read:public/*"},
        {"--anonymous", "read:demo/*,admin"},
        {"--state", "/var/lib/orientd/state"},
        {"--snapshot-ms", "250"},
        {"--state-reset", NULL}, /* a flag without a value */
        {"--http-port", "47801"},
        {"--http-root", "/srv/viewer"},
        {"--http-origin", "https://game.example,http://localhost:8080"},
        {"--max-ws", "7"},
        {"--ws-queue", "65536"},
        {"--ws-idle", "2.5"},
        {"--nats", "nats://10.0.0.1:4222,tls://nats.example:4443"},
        {"--nats-creds", "/etc/orientd/nats.creds"},
        {"--federation", "cell_7-b"},
        {"--nats-buffer", "65536"},
        {"--nats-replicas", "3"},
        {"--config", "/dev/null"}, /* an empty file: nothing in it */
    };
    enum { N = sizeof args / sizeof args[0] };
    /* This test names every flag of the one table that has a value (a new flag fails it until
     * it is added here, with the field it must set). */
    for (size_t i = 0; i < config_flag_count(); i++) {
        bool named = !config_flag_has_default(i);
        for (size_t j = 0; j < N; j++)
            named |= strcmp(args[j][0] + 2, config_flag_name(i)) == 0;
        if (!named)
            fail_msg("--%s is not exercised here", config_flag_name(i));
    }
    char *argv[2 * N + 2] = {(char *)"orientd"};
    int argc = 1;
    for (size_t j = 0; j < N; j++) {
        argv[argc++] = (char *)args[j][0];
        if (args[j][1] != NULL)
            argv[argc++] = (char *)args[j][1];
    }
    struct config c;
    FILE *out = tmpfile(), *err = tmpfile();
    assert_int_equal(config_parse(&c, argc, argv, out, err), CONFIG_RUN);
    fclose(out);
    fclose(err);
    assert_string_equal(c.bind, "::1");
    assert_int_equal(c.port, 0);
    assert_int_equal(c.tick_hz, 1000);
    assert_int_equal(c.mode, MSG_MODE_INTERP);
    assert_true(c.smoothing_ms == 50 && c.max_dps == 90 && c.settle_rad == 0.001);
    assert_true(c.max_mps == 2.5 && c.settle_m == 0.01);
    assert_true(c.interp_delay_ms == 20 && c.max_extrapolate_ms == 30);
    assert_false(c.interp_delay_auto);
    assert_true(c.interp_auto_k == 1.5 && c.interp_auto_c == 2 && c.interp_auto_margin_ms == 3);
    assert_true(c.interp_auto_min_ms == 8 && c.interp_auto_max_ms == 250);
    assert_int_equal(c.max_objects, 3);
    assert_true(c.object_ttl_s == 2.5 && c.sub_timeout_s == 4 && c.keyframe_ms == 0);
    assert_int_equal(c.max_subscribers, 5);
    assert_true(c.rate_limit == 0);
    assert_true(c.tap_rate == 50);
    assert_int_equal(c.max_sources, 99);
    assert_int_equal(c.max_request, 8192);
    assert_int_equal(c.payload_size, 1024);
    assert_int_equal(c.rcvbuf, 0);
    assert_int_equal(c.log_level, LOG_DEBUG);
    assert_string_equal(c.keys, "/etc/orientd/keys");
    assert_string_equal(c.anonymous, "read:public/* read:demo/*,admin"); /* repeats add up */
    assert_string_equal(c.state, "/var/lib/orientd/state");
    assert_true(c.snapshot_ms == 250 && c.state_reset);
    assert_int_equal(c.http_port, 47801);
    assert_false(c.http_auto);
    assert_string_equal(c.http_root, "/srv/viewer");
    assert_string_equal(c.http_origin, "https://game.example,http://localhost:8080");
    assert_int_equal(c.max_ws, 7);
    assert_int_equal(c.ws_queue, 65536);
    assert_true(c.ws_idle_s == 2.5);
    assert_string_equal(c.nats, "nats://10.0.0.1:4222,tls://nats.example:4443");
    assert_string_equal(c.nats_creds, "/etc/orientd/nats.creds");
    assert_string_equal(c.federation, "cell_7-b");
    assert_int_equal(c.nats_buffer, 65536);
    assert_int_equal(c.nats_replicas, 3);
    assert_string_equal(c.config_file, "/dev/null");
}

static void ranges_accept_their_limits_and_refuse_one_past(void **state)
{
    (void)state;
    struct config c;
    int lines;
    static const char *const ok[][2] = {
        {"--tick-hz", "1"},         {"--tick-hz", "1000"},       {"--port", "65535"},
        {"--payload-size", "1024"}, {"--payload-size", "65507"}, {"--max-objects", "1"},
    };
    static const char *const bad[][2] = {
        {"--tick-hz", "0"},
        {"--tick-hz", "1001"},
        {"--tick-hz", "1.5"},
        {"--port", "65536"},
        {"--port", "-1"},
        {"--port", "0x10"}, /* strtod reads hex: ports and counts are decimal digits only */
        {"--port", "1e3"},
        {"--max-objects", "+5"},
        {"--tick-hz", " 60"},
        {"--payload-size", "1023"},
        {"--payload-size", "65508"},
        {"--max-objects", "0"},
        {"--smoothing-ms", "0"},
        {"--smoothing-ms", "nan"},
        {"--smoothing-ms", "1e999"},
        {"--sub-timeout", "abc"},
        {"--mode", "fast"},
        {"--log-level", "loud"},
        {"--bind", "localhost"},
        {"--bind", "1.2.3"},
        {"--interp-delay-ms", "Auto"},
        {"--interp-delay-ms", "60001"},
        {"--interp-auto-k", "-1"},
    };
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++) {
        assert_int_equal(parse(&c, &lines, ok[i][0], ok[i][1], NULL), CONFIG_RUN);
        assert_int_equal(lines, 0);
    }
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(parse(&c, &lines, bad[i][0], bad[i][1], NULL), CONFIG_USAGE);
        assert_int_equal(lines, 1);
    }
}

/* --interp-delay-ms takes a number or auto (and a later number turns auto off again); the
 * floor of the adaptive delay may not be above its ceiling. */
static void the_interp_delay_is_a_number_or_auto(void **state)
{
    (void)state;
    struct config c;
    int lines;
    assert_int_equal(parse(&c, &lines, "--interp-delay-ms", "auto", NULL), CONFIG_RUN);
    assert_true(c.interp_delay_auto);
    char text[32];
    for (size_t i = 0; i < config_flag_count(); i++) {
        if (strcmp(config_flag_name(i), "interp-delay-ms") == 0) {
            assert_true(config_flag_value(&c, i, text, sizeof text));
            assert_string_equal(text, "auto");
        }
    }
    assert_int_equal(
        parse(&c, &lines, "--interp-delay-ms", "auto", "--interp-delay-ms", "40", NULL),
        CONFIG_RUN);
    assert_false(c.interp_delay_auto);
    assert_true(c.interp_delay_ms == 40);
    assert_int_equal(
        parse(&c, &lines, "--interp-auto-min-ms", "50", "--interp-auto-max-ms", "40", NULL),
        CONFIG_USAGE);
    assert_int_equal(lines, 1);
}

static void usage_errors_are_one_line(void **state)
{
    (void)state;
    struct config c;
    int lines;
    assert_int_equal(parse(&c, &lines, "--bogus", NULL), CONFIG_USAGE);
    assert_int_equal(lines, 1);
    assert_int_equal(parse(&c, &lines, "--port", NULL), CONFIG_USAGE);
    assert_int_equal(lines, 1);
    assert_int_equal(parse(&c, &lines, "-x", NULL), CONFIG_USAGE);
    assert_int_equal(lines, 1);
    assert_int_equal(parse(&c, &lines, "stray", NULL), CONFIG_USAGE);
    assert_int_equal(lines, 1);
}

static void help_and_version_exit_and_parsing_again_starts_from_defaults(void **state)
{
    (void)state;
    struct config c;
    assert_int_equal(parse(&c, NULL, "--help", NULL), CONFIG_EXIT);
    assert_int_equal(parse(&c, NULL, "-V", NULL), CONFIG_EXIT);
    assert_int_equal(parse(&c, NULL, "--tick-hz", "7", NULL), CONFIG_RUN);
    assert_int_equal(c.tick_hz, 7);
    assert_int_equal(parse(&c, NULL, NULL), CONFIG_RUN);
    assert_int_equal(c.tick_hz, 60);
}

static void help_names_every_flag_with_a_default(void **state)
{
    (void)state;
    char buf[8192];
    FILE *f = tmpfile();
    config_usage(f);
    rewind(f);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    for (size_t i = 0; i < config_flag_count(); i++) { /* the one table, walked */
        char flag[64];
        snprintf(flag, sizeof flag, "--%s ", config_flag_name(i));
        char *line = strstr(buf, flag);
        if (line == NULL) { /* a flag without a value ends its column with spaces too */
            snprintf(flag, sizeof flag, "--%s", config_flag_name(i));
            line = strstr(buf, flag);
        }
        assert_non_null(line);
        char *end = strchr(line, '\n');
        *end = '\0';
        if (config_flag_has_default(i)) {
            assert_non_null(strstr(line, "(default "));
        }
        *end = '\n';
    }
    assert_null(config_flag_name(config_flag_count()));
}

/* Writes text to a fresh temporary file; its path in path (PATH_MAX bytes). */
static void config_file(char *path, const char *text)
{
    strcpy(path, "/tmp/orient-config-XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    assert_true(fputs(text, f) >= 0);
    assert_int_equal(fclose(f), 0);
}

/* parse() with err's text kept, for the message checks. */
static enum config_result parse_msg(struct config *cfg, char *msg, size_t cap, const char *a,
                                    const char *b, const char *c)
{
    char *argv[] = {(char *)"orientd", (char *)a, (char *)b, (char *)c, NULL};
    int argc = c ? 4 : b ? 3 : 2;
    FILE *out = tmpfile(), *err = tmpfile();
    enum config_result r = config_parse(cfg, argc, argv, out, err);
    rewind(err);
    size_t n = fread(msg, 1, cap - 1, err);
    msg[n] = '\0';
    fclose(out);
    fclose(err);
    return r;
}

static void a_config_file_sets_what_the_flags_set_and_the_flags_override_it(void **state)
{
    (void)state;
    char path[64];
    config_file(path, "# orientd.conf\n"
                      "\n"
                      "tick-hz = 120\n"
                      "  mode=interp  \n"
                      "smoothing-ms = 40\t# a comment after a value\n"
                      "   # an indented comment\n"
                      "anonymous = read:public/*   # another\n"
                      "anonymous = admin\n"
                      "state = /var/lib/orientd/a#b\n" /* a '#' inside a value is kept */
                      "state-reset = true\n"
                      "port = 5000\n");
    struct config c;
    assert_int_equal(parse(&c, NULL, "--config", path, "--port", "6000", NULL), CONFIG_RUN);
    assert_int_equal(c.tick_hz, 120);
    assert_int_equal(c.mode, MSG_MODE_INTERP);
    assert_true(c.smoothing_ms == 40);
    assert_string_equal(c.anonymous, "read:public/* admin");
    assert_string_equal(c.state, "/var/lib/orientd/a#b");
    assert_true(c.state_reset);
    assert_int_equal(c.port, 6000); /* the flag wins, before or after --config */
    assert_int_equal(parse(&c, NULL, "--port", "6001", "--config", path, NULL), CONFIG_RUN);
    assert_int_equal(c.port, 6001);
    unlink(path);
}

static void a_bad_config_file_is_one_line_naming_the_file_and_the_line(void **state)
{
    (void)state;
    static const struct {
        const char *text, *says;
    } cases[] = {
        {"tick-hz = 60\nwarp = 9\n", ":2: unknown key \"warp\""},
        {"tick-hz = 60\n\ntick-hz = 5000\n", ":3: --tick-hz 5000: out of range"},
        {"mode = fast\n", ":1: --mode fast: expected snap, follow or interp"},
        {"state-reset = yes\n", ":1: --state-reset yes: expected true or false"},
        {"just words\n", ":1: expected key = value"},
        {"help = 1\n", ":1: unknown key \"help\""},
        {"config = /etc/other\n", ":1: unknown key \"config\""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char path[64], msg[512];
        config_file(path, cases[i].text);
        struct config c;
        assert_int_equal(parse_msg(&c, msg, sizeof msg, "--config", path, NULL), CONFIG_USAGE);
        if (strstr(msg, path) == NULL || strstr(msg, cases[i].says) == NULL)
            fail_msg("%s: got \"%s\", want %s", cases[i].text, msg, cases[i].says);
        assert_non_null(strchr(msg, '\n'));
        assert_null(strchr(strchr(msg, '\n') + 1, '\n')); /* one line */
        unlink(path);
    }
    char msg[512];
    struct config c;
    assert_int_equal(parse_msg(&c, msg, sizeof msg, "--config", "/nonexistent/orientd.conf", NULL),
                     CONFIG_USAGE);
    assert_non_null(strstr(msg, "/nonexistent/orientd.conf: No such file"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_config_file_sets_what_the_flags_set_and_the_flags_override_it),
        cmocka_unit_test(a_bad_config_file_is_one_line_naming_the_file_and_the_line),
        cmocka_unit_test(defaults_are_those_of_the_readme),
        cmocka_unit_test(every_flag_sets_its_field),
        cmocka_unit_test(ranges_accept_their_limits_and_refuse_one_past),
        cmocka_unit_test(usage_errors_are_one_line),
        cmocka_unit_test(the_interp_delay_is_a_number_or_auto),
        cmocka_unit_test(the_http_port_is_a_port_off_or_auto),
        cmocka_unit_test(nats_urls_and_the_federation_name_are_checked),
        cmocka_unit_test(help_and_version_exit_and_parsing_again_starts_from_defaults),
        cmocka_unit_test(help_names_every_flag_with_a_default),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
