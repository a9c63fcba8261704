/* tests/integration/cli/test_cli_args.c: unit tests (cmocka) of orientctl's argument parsing:
 * strict numbers, the ORIENTATION forms and their quaternions, Euler sequences, and cli_parse's
 * handling of negative values, option placement, the environment and usage errors; the pose
 * options of set and rotate and their own smoothing settings, tf's two names and --follow,
 * watch's and monitor's spaces. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "args.h"
#include "cli.h"

#define PI 3.14159265358979323846

static double angle_between(quat a, quat b)
{
    quat na, nb;
    quat_normalize(a, &na);
    quat_normalize(b, &nb);
    return quat_angle(na, nb);
}

static void numbers_are_plain_finite_decimals(void **state)
{
    (void)state;
    static const char *good[] = {"0", "-0.5", "+2", "1e-3", "1E+2", ".5", "3.", "-0"};
    static const double want[] = {0, -0.5, 2, 1e-3, 100, 0.5, 3, -0.0};
    static const char *bad[] = {"",      "abc",    "1.5x", "inf", "-inf", "nan", "NaN", "0x10",
                                "1e999", "-1e999", " 1",   "1 ",  "e",    ".",   "--1", "1,5"};
    double v;
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        assert_true(args_parse_double(good[i], &v));
        assert_true(v == want[i]);
    }
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_false(args_parse_double(bad[i], &v));
    assert_false(args_parse_double(NULL, &v));
}

static void integers_are_checked_against_their_range(void **state)
{
    (void)state;
    uint64_t v;
    assert_true(args_parse_u64("4294967295", 0, UINT32_MAX, &v));
    assert_int_equal(v, 4294967295u);
    assert_false(args_parse_u64("4294967296", 0, UINT32_MAX, &v));
    assert_true(args_parse_u64("0", 0, 10, &v));
    assert_false(args_parse_u64("0", 1, 10, &v));
    assert_false(args_parse_u64("-1", 0, 10, &v));
    assert_false(args_parse_u64("+1", 0, 10, &v));
    assert_false(args_parse_u64("1.0", 0, 10, &v));
    assert_false(args_parse_u64("", 0, 10, &v));
    assert_false(args_parse_u64("99999999999999999999999", 0, UINT64_MAX, &v));
}

static quat orient(enum args_orient_form form, const char *const *vals, const char *order, bool deg)
{
    struct args_orient o = {.deg = deg};
    char err[ARGS_ERR_MAX];
    memcpy(o.order, "ZYX", 4);
    if (order)
        assert_true(args_euler_order("--order", order, o.order, err, sizeof err));
    assert_true(args_orient_numbers(&o, form, vals, err, sizeof err));
    quat q;
    assert_true(args_orient_to_quat(&o, &q, err, sizeof err));
    return q;
}

static void every_orientation_form_gives_its_quaternion(void **state)
{
    (void)state;
    const char *qv[] = {"2", "0", "0", "2"};
    quat q = orient(ARGS_ORIENT_QUAT, qv, NULL, false);
    assert_true(q.w == 2 && q.z == 2); /* as typed: the daemon normalizes */

    const char *aa[] = {"0", "0", "3", "90"};
    q = orient(ARGS_ORIENT_AXIS_ANGLE, aa, NULL, true);
    assert_true(angle_between(q, quat_from_axis_angle((vec3){0, 0, 1}, PI / 2)) < 1e-12);

    const char *rv[] = {"0", "0.3", "0.4"};
    q = orient(ARGS_ORIENT_ROTVEC, rv, NULL, false);
    assert_true(angle_between(q, quat_from_axis_angle((vec3){0, 0.6, 0.8}, 0.5)) < 1e-12);

    const char *eu[] = {"90", "0", "0"};
    q = orient(ARGS_ORIENT_EULER, eu, NULL, true); /* ZYX: yaw 90 about z */
    assert_true(angle_between(q, quat_from_axis_angle((vec3){0, 0, 1}, PI / 2)) < 1e-12);

    const char *ex[] = {"0.1", "0.2", "0.3"};
    quat want;
    assert_true(quat_from_euler("xyz", (vec3){0.1, 0.2, 0.3}, &want));
    q = orient(ARGS_ORIENT_EULER, ex, "xyz", false);
    assert_true(angle_between(q, want) < 1e-15);
}

static void a_zero_axis_with_an_angle_is_refused_and_a_bad_number_named(void **state)
{
    (void)state;
    struct args_orient o = {0};
    char err[ARGS_ERR_MAX];
    quat q;
    const char *zero[] = {"0", "0", "0", "1"};
    assert_true(args_orient_numbers(&o, ARGS_ORIENT_AXIS_ANGLE, zero, err, sizeof err));
    assert_false(args_orient_to_quat(&o, &q, err, sizeof err));
    assert_non_null(strstr(err, "length zero"));

    const char *bad[] = {"1", "two", "3"};
    assert_false(args_orient_numbers(&o, ARGS_ORIENT_ROTVEC, bad, err, sizeof err));
    assert_non_null(strstr(err, "--rotvec: \"two\""));

    struct args_orient none = {0};
    assert_false(args_orient_to_quat(&none, &q, err, sizeof err));
}

static void exactly_the_24_euler_sequences_are_accepted(void **state)
{
    (void)state;
    const char *axes = "XYZ";
    char order[4], err[ARGS_ERR_MAX], seq[4] = {0};
    int accepted = 0;
    for (int lower = 0; lower < 2; lower++) {
        for (int i = 0; i < 27; i++) {
            for (int k = 0; k < 3; k++) {
                char c = axes[(i / (k == 0 ? 1 : k == 1 ? 3 : 9)) % 3];
                seq[k] = lower ? (char)(c + ('a' - 'A')) : c;
            }
            bool ok = args_euler_order("--order", seq, order, err, sizeof err);
            assert_int_equal(ok, seq[0] != seq[1] && seq[1] != seq[2]);
            accepted += ok;
        }
    }
    assert_int_equal(accepted, 24);
    assert_false(args_euler_order("--order", "XyZ", order, err, sizeof err));
    assert_false(args_euler_order("--order", "ZYXZ", order, err, sizeof err));
    assert_false(args_euler_order("--order", "", order, err, sizeof err));
}

/* ---- cli_parse ----------------------------------------------------------------------------- */

struct parsed {
    int rc;
    struct cli_args a;
    char out[8192], err[1024];
};

static void parse(struct parsed *p, const char *env_host, const char *env_port, ...)
{
    char *argv[64] = {"orientctl"};
    int argc = 1;
    va_list ap;
    va_start(ap, env_port);
    for (const char *s; (s = va_arg(ap, const char *)) != NULL;)
        argv[argc++] = (char *)s;
    va_end(ap);
    FILE *out = fmemopen(p->out, sizeof p->out, "w");
    FILE *err = fmemopen(p->err, sizeof p->err, "w");
    assert_non_null(out);
    assert_non_null(err);
    struct cli_env env = {env_host, env_port, NULL, NULL};
    p->rc = cli_parse(argc, argv, &env, &p->a, out, err);
    fclose(out);
    fclose(err);
}

static void negative_numbers_are_values_and_global_options_go_anywhere(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "set", "arm", "--quat", "-1", "-0.5", "-0", "-2e-3", "--json", "-p",
          "9000", "--seq", "7", "--mode", "interp", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_string_equal(p.a.cmd->name, "set");
    assert_string_equal(p.a.pos[0], "arm");
    assert_true(p.a.orient.v[0] == -1 && p.a.orient.v[1] == -0.5 && p.a.orient.v[3] == -2e-3);
    assert_true(p.a.json);
    assert_int_equal(p.a.port, 9000);
    assert_true(p.a.has_seq && p.a.seq == 7);
    assert_int_equal(p.a.mode, MSG_MODE_INTERP);
}

static void the_environment_gives_defaults_that_options_override(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "ping", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_string_equal(p.a.host, "127.0.0.1");
    assert_int_equal(p.a.port, 47800);
    assert_int_equal(p.a.timeout_ms, 1000);
    parse(&p, "::1", "5000", "ping", NULL);
    assert_string_equal(p.a.host, "::1");
    assert_int_equal(p.a.port, 5000);
    parse(&p, "::1", "5000", "--host=example.org", "--port=6000", "--timeout", "20", "ping", NULL);
    assert_string_equal(p.a.host, "example.org");
    assert_int_equal(p.a.port, 6000);
    assert_int_equal(p.a.timeout_ms, 20);
    parse(&p, NULL, "seventy", "ping", NULL);
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "ORIENT_PORT"));
    assert_int_equal(strchr(p.err, '\n') - p.err + 1, (long)strlen(p.err));
}

/* $ORIENT_PORT is read only when it gives the port: after the whole command line, so neither
 * -p nor --help, --version or another usage error is hidden behind a bad value in it. */
static void a_bad_orient_port_matters_only_when_it_is_used(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, "abc", "-p", "47999", "ping", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.port, 47999);
    parse(&p, NULL, "abc", "ping", "--port=6000", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.port, 6000);
    parse(&p, NULL, "abc", "--help", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_null(p.a.cmd);
    assert_non_null(strstr(p.out, "Usage: orientctl"));
    parse(&p, NULL, "abc", "help", "list", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_non_null(strstr(p.out, "Usage: orientctl [OPTIONS] list"));
    parse(&p, NULL, "abc", "--version", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_non_null(strstr(p.out, "orientctl " ORIENT_VERSION));
    parse(&p, NULL, "abc", "get", NULL); /* the command line's own error is the one reported */
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "missing argument"));
    assert_null(strstr(p.err, "ORIENT_PORT"));
    parse(&p, NULL, "0", "get", "a", NULL); /* used: still a usage error naming it */
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "ORIENT_PORT=\"0\""));
    assert_non_null(strstr(p.err, "'orientctl get --help'"));
}

static void help_and_version_print_and_run_nothing(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "watch", "--help", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_null(p.a.cmd);
    assert_non_null(strstr(p.out, "Usage: orientctl [OPTIONS] watch"));
    parse(&p, NULL, NULL, "--version", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_null(p.a.cmd);
    assert_non_null(strstr(p.out, "orientctl " ORIENT_VERSION));
}

static void usage_errors_are_one_line_pointing_to_help(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "get", "a", "--euler", "QQQ", NULL);
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "\"QQQ\" is not an Euler sequence"));
    assert_non_null(strstr(p.err, "'orientctl get --help'"));
    assert_int_equal(strchr(p.err, '\n') - p.err + 1, (long)strlen(p.err));
    parse(&p, NULL, NULL, "rotate", "a", "--rotvec", "1", "2", NULL);
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "--rotvec needs 3 values"));
    parse(&p, NULL, NULL, "watch", "--euler", "ZYX", "--deg", "--hz", "1001", NULL);
    assert_int_equal(p.rc, CLI_EUSAGE);
    assert_non_null(strstr(p.err, "--hz"));
}

static void watch_takes_globs_and_the_euler_order_to_show(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "watch", "arm/*", "player-?", "--euler", "zyx", "--deg", "--count", "5",
          "--duration", "1.5", "--hz", "30", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.npos, 2);
    assert_string_equal(p.a.show_euler, "zyx");
    assert_true(p.a.deg);
    assert_int_equal(p.a.count, 5);
    assert_true(p.a.duration == 1.5 && p.a.hz == 30);
}

/* The one line of a usage error, naming why. */
static void assert_usage(const struct parsed *p, const char *why)
{
    assert_int_equal(p->rc, CLI_EUSAGE);
    if (!strstr(p->err, why))
        fail_msg("usage error \"%s\" does not say \"%s\"", p->err, why);
    assert_non_null(strstr(p->err, "--help"));
    assert_int_equal(strchr(p->err, '\n') - p->err + 1, (long)strlen(p->err));
}

static void set_takes_a_position_and_a_parent_instead_of_an_orientation(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "set", "arm", "--pos", "1", "-2", "0.5", "--parent", "base", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.orient.form, ARGS_ORIENT_NONE);
    assert_true(p.a.has_p && p.a.p.x == 1 && p.a.p.y == -2 && p.a.p.z == 0.5);
    assert_string_equal(p.a.parent, "base");
    assert_false(p.a.detach);
    parse(&p, NULL, NULL, "set", "arm", "--detach", NULL); /* a move alone is an update */
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.detach && !p.a.has_p && p.a.parent == NULL);
    parse(&p, NULL, NULL, "set", "arm", "--parent", "base", "--quat", "1", "0", "0", "0", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.orient.form, ARGS_ORIENT_QUAT);
    parse(&p, NULL, NULL, "set", "arm", "--pos=1", "2", "3", NULL);
    assert_usage(&p, "--pos does not take \"=value\"");
}

static void rotate_takes_a_translation_along_its_own_axes_with_local(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "rotate", "arm", "--translate", "-0", "-1e-3", "4", "--local", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.orient.form, ARGS_ORIENT_NONE);
    assert_true(p.a.has_p && p.a.p.y == -1e-3 && p.a.p.z == 4);
    assert_true(p.a.local);
    parse(&p, NULL, NULL, "rotate", "arm", "--rotvec", "0", "0", "1", "--translate", "1", "2", "3",
          "--detach", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.has_p && p.a.detach && p.a.orient.form == ARGS_ORIENT_ROTVEC);
}

static void an_update_without_orientation_or_move_is_a_usage_error(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "set", "a", "--mode", "snap", "--seq", "3", NULL);
    assert_usage(&p, "set needs an orientation");
    assert_non_null(strstr(p.err, "--pos, --parent or --detach"));
    parse(&p, NULL, NULL, "rotate", "a", "--local", NULL);
    assert_usage(&p, "rotate needs an orientation");
    assert_non_null(strstr(p.err, "--translate, --parent or --detach"));
    parse(&p, NULL, NULL, "set", "a", "--pos", "1", "2", "3", "--order", "XYZ", NULL);
    assert_usage(&p, "--order goes with --euler");
}

static void the_pose_options_are_checked_before_anything_is_sent(void **state)
{
    (void)state;
    char long_name[MSG_NAME_MAX + 2];
    memset(long_name, 'n', sizeof long_name - 1);
    long_name[sizeof long_name - 1] = '\0';
    struct parsed p;
    parse(&p, NULL, NULL, "set", "a", "--pos", "1", "2", NULL);
    assert_usage(&p, "--pos needs 3 values");
    parse(&p, NULL, NULL, "set", "a", "--pos", "1", "2", "1e999", NULL);
    assert_usage(&p, "--pos: \"1e999\" is not a finite decimal number");
    parse(&p, NULL, NULL, "rotate", "a", "--translate", "nan", "0", "0", NULL);
    assert_usage(&p, "--translate: \"nan\" is not a finite");
    parse(&p, NULL, NULL, "set", "a", "--pos", "1", "2", "3", "--pos", "4", "5", "6", NULL);
    assert_usage(&p, "give --pos only once");
    parse(&p, NULL, NULL, "set", "a", "--translate", "1", "2", "3", NULL);
    assert_usage(&p, "--translate is not an option of set");
    parse(&p, NULL, NULL, "rotate", "a", "--pos", "1", "2", "3", NULL);
    assert_usage(&p, "--pos is not an option of rotate");
    parse(&p, NULL, NULL, "set", "a", "--parent", "b", "--detach", NULL);
    assert_usage(&p, "give only one of --parent and --detach");
    parse(&p, NULL, NULL, "set", "a", "--detach", "--detach", NULL);
    assert_usage(&p, "give only one of --parent and --detach");
    parse(&p, NULL, NULL, "set", "a", "--parent", "has space", NULL);
    assert_usage(&p, "--parent: \"has space\" is not a name");
    parse(&p, NULL, NULL, "set", "a", "--parent", long_name, NULL);
    assert_usage(&p, "is not a name");
    long_name[MSG_NAME_MAX] = '\0'; /* exactly the limit: a name */
    parse(&p, NULL, NULL, "set", "a", "--parent", long_name, NULL);
    assert_int_equal(p.rc, CLI_OK);
    parse(&p, NULL, NULL, "get", "a", "--parent", "b", NULL);
    assert_usage(&p, "--parent is not an option of get");
    parse(&p, NULL, NULL, "spin", "a", "--axis", "0", "0", "1", "--dps", "9", "--pos", "1", "2",
          "3", NULL);
    assert_usage(&p, "--pos is not an option of spin");
}

static void tf_takes_two_names_and_follow_takes_the_rate_and_the_end(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "tf", "world/base", "arm", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_string_equal(p.a.cmd->name, "tf");
    assert_int_equal(p.a.npos, 2);
    assert_false(p.a.follow);
    parse(&p, NULL, NULL, "tf", "a", "b", "-f", "--hz", "5", "-c", "3", "-d", "2.5", "--euler",
          "xyz", "--deg", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.follow && p.a.hz == 5 && p.a.count == 3 && p.a.duration == 2.5);
    assert_string_equal(p.a.show_euler, "xyz");
    parse(&p, NULL, NULL, "tf", "a", NULL);
    assert_usage(&p, "tf: missing argument");
    parse(&p, NULL, NULL, "tf", "a", "b", "c", NULL);
    assert_usage(&p, "too many arguments");
    parse(&p, NULL, NULL, "tf", "a", "has space", NULL);
    assert_usage(&p, "TO \"has space\" is not a name");
    parse(&p, NULL, NULL, "tf", "", "b", NULL);
    assert_usage(&p, "FROM \"\" is not a name");
    parse(&p, NULL, NULL, "tf", "a", "b", "--count", "3", NULL);
    assert_usage(&p, "--hz, --count and --duration go with --follow");
    parse(&p, NULL, NULL, "tf", "a", "b", "--duration", "1", NULL);
    assert_usage(&p, "go with --follow");
    parse(&p, NULL, NULL, "tf", "a", "b", "--follow", "--hz", "0.01", NULL);
    assert_usage(&p, "--hz");
    parse(&p, NULL, NULL, "tf", "a", "b", "--local", NULL);
    assert_usage(&p, "--local is not an option of tf");
    parse(&p, NULL, NULL, "--follow", "tf", "a", "b", NULL);
    assert_usage(&p, "--follow must follow a command");
}

static void watch_and_monitor_take_local_and_velocity(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "watch", "arm/*", "--local", "--velocity", "--count", "2", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.local && p.a.velocity);
    parse(&p, NULL, NULL, "monitor", "--velocity", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.velocity && !p.a.local);
    parse(&p, NULL, NULL, "rotate", "a", "--velocity", NULL);
    assert_usage(&p, "--velocity is not an option of rotate");
}

static void tree_takes_globs_and_no_options_of_its_own(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "tree", "arm/*", "base", "--json", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_string_equal(p.a.cmd->name, "tree");
    assert_int_equal(p.a.npos, 2);
    assert_true(p.a.json);
    parse(&p, NULL, NULL, "tree", "--local", NULL);
    assert_usage(&p, "--local is not an option of tree");
}

static void a_setting_is_milliseconds_in_range_auto_for_the_delay_or_default(void **state)
{
    (void)state;
    char err[ARGS_ERR_MAX];
    enum msg_setting k = MSG_SETTING_KEEP;
    double ms = -1;
    assert_true(
        args_parse_setting("--tau-ms", "250.5", MSG_TAU_MS_MAX, false, &k, &ms, err, sizeof err));
    assert_true(k == MSG_SETTING_VALUE && ms == 250.5);
    assert_true(
        args_parse_setting("--tau-ms", "3600000", MSG_TAU_MS_MAX, false, &k, &ms, err, sizeof err));
    assert_true(ms == MSG_TAU_MS_MAX);
    assert_true(
        args_parse_setting("--tau-ms", "-0", MSG_TAU_MS_MAX, false, &k, &ms, err, sizeof err));
    assert_true(ms == 0 && !signbit(ms)); /* sent as 0, not -0 */
    assert_true(
        args_parse_setting("--tau-ms", "default", MSG_TAU_MS_MAX, false, &k, &ms, err, sizeof err));
    assert_int_equal(k, MSG_SETTING_DAEMON);
    assert_true(
        args_parse_setting("--delay-ms", "auto", MSG_DELAY_MS_MAX, true, &k, &ms, err, sizeof err));
    assert_int_equal(k, MSG_SETTING_AUTO);
    assert_true(
        args_parse_setting("--delay-ms", "1e-3", MSG_DELAY_MS_MAX, true, &k, &ms, err, sizeof err));
    assert_true(k == MSG_SETTING_VALUE && ms == 1e-3);
    static const char *bad[] = {"-1",   "3600000.5", "1e999", "nan", "inf", "",
                                "Auto", "DEFAULT",   "null",  "5ms", " 5"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        k = MSG_SETTING_KEEP;
        assert_false(args_parse_setting("--tau-ms", bad[i], MSG_TAU_MS_MAX, false, &k, &ms, err,
                                        sizeof err));
        assert_int_equal(k, MSG_SETTING_KEEP); /* untouched */
        assert_non_null(strstr(err, "--tau-ms: \""));
        assert_non_null(strstr(err, "is not a number of milliseconds in 0..3600000 or default"));
    }
    assert_false(args_parse_setting("--tau-ms", "auto", MSG_TAU_MS_MAX, false, &k, &ms, err,
                                    sizeof err)); /* auto is the delay's only */
    assert_false(args_parse_setting("--delay-ms", "60000.001", MSG_DELAY_MS_MAX, true, &k, &ms, err,
                                    sizeof err));
    assert_string_equal(err, "--delay-ms: \"60000.001\" is not a number of milliseconds in "
                             "0..60000, auto or default");
    assert_false(
        args_parse_setting("--delay-ms", NULL, MSG_DELAY_MS_MAX, true, &k, &ms, err, sizeof err));
}

static void set_and_rotate_take_the_objects_own_smoothing(void **state)
{
    (void)state;
    struct parsed p;
    parse(&p, NULL, NULL, "set", "cam", "--quat", "1", "0", "0", "0", "--tau-ms", "300",
          "--delay-ms=auto", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.smoothing.tau == MSG_SETTING_VALUE && p.a.smoothing.tau_ms == 300);
    assert_int_equal(p.a.smoothing.delay, MSG_SETTING_AUTO);
    parse(&p, NULL, NULL, "rotate", "cam", "--rotvec", "0", "0", "1", "--delay-ms", "12.5",
          "--tau-ms", "default", NULL);
    assert_int_equal(p.rc, CLI_OK);
    assert_int_equal(p.a.smoothing.tau, MSG_SETTING_DAEMON);
    assert_true(p.a.smoothing.delay == MSG_SETTING_VALUE && p.a.smoothing.delay_ms == 12.5);
    parse(&p, NULL, NULL, "set", "cam", "--pos", "1", "2", "3", NULL); /* absent: kept */
    assert_int_equal(p.rc, CLI_OK);
    assert_true(p.a.smoothing.tau == MSG_SETTING_KEEP && p.a.smoothing.delay == MSG_SETTING_KEEP);
    parse(&p, NULL, NULL, "set", "cam", "--tau-ms", "1", "--tau-ms", "2", "--detach", NULL);
    assert_int_equal(p.rc, CLI_OK); /* like --mode: the last one given */
    assert_true(p.a.smoothing.tau_ms == 2);
    parse(&p, NULL, NULL, "set", "cam", "--tau-ms", "-5", "--detach", NULL); /* a value */
    assert_usage(&p, "--tau-ms: \"-5\" is not a number of milliseconds in 0..3600000");
    parse(&p, NULL, NULL, "rotate", "cam", "--rotvec", "0", "0", "1", "--delay-ms", "60001", NULL);
    assert_usage(&p, "--delay-ms: \"60001\" is not a number of milliseconds in 0..60000, auto");
    parse(&p, NULL, NULL, "set", "cam", "--tau-ms", "auto", "--detach", NULL);
    assert_usage(&p, "--tau-ms: \"auto\" is not a number");
    parse(&p, NULL, NULL, "set", "cam", "--delay-ms", NULL);
    assert_usage(&p, "--delay-ms needs 1 value");
    parse(&p, NULL, NULL, "set", "cam", "--delay-ms", "auto", NULL); /* a setting alone */
    assert_usage(&p, "set needs an orientation");
    parse(&p, NULL, NULL, "get", "cam", "--tau-ms", "5", NULL);
    assert_usage(&p, "--tau-ms is not an option of get");
    parse(&p, NULL, NULL, "spin", "s", "--axis", "0", "0", "1", "--dps", "9", "--delay-ms", "5",
          NULL);
    assert_usage(&p, "--delay-ms is not an option of spin");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(numbers_are_plain_finite_decimals),
        cmocka_unit_test(integers_are_checked_against_their_range),
        cmocka_unit_test(every_orientation_form_gives_its_quaternion),
        cmocka_unit_test(a_zero_axis_with_an_angle_is_refused_and_a_bad_number_named),
        cmocka_unit_test(exactly_the_24_euler_sequences_are_accepted),
        cmocka_unit_test(negative_numbers_are_values_and_global_options_go_anywhere),
        cmocka_unit_test(the_environment_gives_defaults_that_options_override),
        cmocka_unit_test(a_bad_orient_port_matters_only_when_it_is_used),
        cmocka_unit_test(help_and_version_print_and_run_nothing),
        cmocka_unit_test(usage_errors_are_one_line_pointing_to_help),
        cmocka_unit_test(watch_takes_globs_and_the_euler_order_to_show),
        cmocka_unit_test(set_takes_a_position_and_a_parent_instead_of_an_orientation),
        cmocka_unit_test(rotate_takes_a_translation_along_its_own_axes_with_local),
        cmocka_unit_test(an_update_without_orientation_or_move_is_a_usage_error),
        cmocka_unit_test(the_pose_options_are_checked_before_anything_is_sent),
        cmocka_unit_test(tf_takes_two_names_and_follow_takes_the_rate_and_the_end),
        cmocka_unit_test(watch_and_monitor_take_local_and_velocity),
        cmocka_unit_test(tree_takes_globs_and_no_options_of_its_own),
        cmocka_unit_test(a_setting_is_milliseconds_in_range_auto_for_the_delay_or_default),
        cmocka_unit_test(set_and_rotate_take_the_objects_own_smoothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
