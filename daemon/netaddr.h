/* daemon/netaddr.h: the daemon's one network-address type: a peer's IPv4 or IPv6 address and
 * port as the socket gave it, with its canonical bytes (for hashing, comparing and cookies), its
 * sockaddr and length (for sending) and its text (for logs). This is the one place that switches
 * on the address family; everything else takes a struct netaddr.
 *
 * The canonical key is family, port, IPv6 scope and address in fixed positions, zero-padded, so
 * two sockaddrs of the same endpoint give the same key whatever their unused bytes hold. An IPv4
 * address and its IPv6-mapped form (::ffff:a.b.c.d) are different endpoints: the socket reports
 * one or the other, consistently.
 *
 * A connection address (netaddr_set_conn) names a peer on a stream transport (a WebSocket): the
 * peer's TCP address plus the transport's connection number, under a family of its own, so it
 * can never equal a UDP endpoint and two connections from one host stay apart. It cannot be sent
 * a datagram (its len is 0): whoever sends to an address checks netaddr_is_conn first. */
#ifndef ORIENTD_NETADDR_H
#define ORIENTD_NETADDR_H

#include <netinet/in.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>

/* The canonical bytes: family (2, host order), port (2, network order), scope (4, host order),
 * address (16; IPv4 in the first 4). */
#define NETADDR_KEY_BYTES 24
/* Longest text netaddr_format writes, NUL included: "ws:" (connections) + "[" + an IPv6 address
 * (45) + "]:" + a port (5) + NUL. */
#define NETADDR_TEXT_MAX 59
/* The family a connection address's key carries: no AF_ value is this large. */
#define NETADDR_CONN_FAMILY 0xC0DEu

struct netaddr_key {
    uint8_t b[NETADDR_KEY_BYTES];
};

struct netaddr {
    union {
        struct sockaddr sa;
        struct sockaddr_in in4;
        struct sockaddr_in6 in6;
    } u;
    socklen_t len; /* sizeof the sockaddr of its family; 0 for a connection address */
    struct netaddr_key key;
};

/* Fills a from sa (AF_INET or AF_INET6). 0, or UV_EAFNOSUPPORT for NULL or any other family
 * (a is then zeroed). */
int netaddr_set(struct netaddr *a, const struct sockaddr *sa);

/* A connection address: the peer's TCP address (AF_INET or AF_INET6) and the transport's
 * number for the connection. 0, or UV_EAFNOSUPPORT as netaddr_set. */
int netaddr_set_conn(struct netaddr *a, const struct sockaddr *peer, uint32_t conn);

/* True for an address made by netaddr_set_conn; its connection number. */
bool netaddr_is_conn(const struct netaddr *a);
uint32_t netaddr_conn(const struct netaddr *a);

/* True if the two are the same endpoint (equal keys). */
bool netaddr_equal(const struct netaddr *a, const struct netaddr *b);
bool netaddr_key_equal(const struct netaddr_key *a, const struct netaddr_key *b);

/* The port, in host byte order. */
uint16_t netaddr_port(const struct netaddr *a);

/* "127.0.0.1" or "[::1]" into buf (at most cap bytes, NUL-terminated); returns its length. */
size_t netaddr_format_host(const struct netaddr *a, char *buf, size_t cap);

/* "127.0.0.1:47800" or "[::1]:47800" (with "ws:" before it for a connection) into buf (at most cap
 * bytes, NUL-terminated); returns its length. NETADDR_TEXT_MAX bytes always suffice. */
size_t netaddr_format(const struct netaddr *a, char *buf, size_t cap);

#endif /* ORIENTD_NETADDR_H */
