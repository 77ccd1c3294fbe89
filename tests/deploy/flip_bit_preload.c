// An LD_PRELOAD shim for security_test.sh: flips one bit in the middle of the SMNET_FLIP_NTH-th datagram
// of at least SMNET_FLIP_MIN_BYTES bytes that the process sends with sendmsg (Cyclone DDS's one send
// call), as a faulty link or an attacker on the wire would, and says so on stderr. Only that datagram is
// changed; a retransmission of it goes out intact.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/uio.h>

typedef ssize_t (*SendMsg)(int, const struct msghdr*, int);

static atomic_long large_datagrams;

static long EnvLong(const char* name, long fallback) {
  const char* text = getenv(name);
  return text != NULL && *text != '\0' ? strtol(text, NULL, 10) : fallback;
}

ssize_t sendmsg(int fd, const struct msghdr* message, int flags) {
  static SendMsg real_sendmsg = NULL;
  if (real_sendmsg == NULL) real_sendmsg = (SendMsg)dlsym(RTLD_NEXT, "sendmsg");
  size_t bytes = 0;
  for (size_t i = 0; i < message->msg_iovlen; ++i) bytes += message->msg_iov[i].iov_len;
  if (bytes < (size_t)EnvLong("SMNET_FLIP_MIN_BYTES", 8192) ||
      atomic_fetch_add(&large_datagrams, 1) + 1 != EnvLong("SMNET_FLIP_NTH", 3)) {
    return real_sendmsg(fd, message, flags);
  }
  // The datagram gathered into one buffer, so that the flip does not touch the sender's memory.
  unsigned char* copy = malloc(bytes);
  if (copy == NULL) return real_sendmsg(fd, message, flags);
  size_t at = 0;
  for (size_t i = 0; i < message->msg_iovlen; ++i) {
    memcpy(copy + at, message->msg_iov[i].iov_base, message->msg_iov[i].iov_len);
    at += message->msg_iov[i].iov_len;
  }
  copy[bytes / 2] ^= 0x10;
  fprintf(stderr, "flip_bit_preload: flipped bit 4 of byte %zu of a %zu-byte datagram\n", bytes / 2, bytes);
  struct iovec one = {copy, bytes};
  struct msghdr flipped = *message;
  flipped.msg_iov = &one;
  flipped.msg_iovlen = 1;
  const ssize_t sent = real_sendmsg(fd, &flipped, flags);
  free(copy);
  return sent;
}
