#include "sa_rl/common/auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/core_names.h>
#include <openssl/hmac.h>
#include <openssl/params.h>
#include <openssl/rand.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <vector>

#include "sa_rl/common/error.h"

namespace sa_rl::auth {
namespace {

std::string hex(const Digest& d) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (uint8_t b : d) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void append_u64(std::vector<uint8_t>& out, uint64_t v) {
  for (int k = 0; k < 8; ++k) out.push_back(static_cast<uint8_t>(v >> (8 * k)));
}

void append_field(std::vector<uint8_t>& out, const uint8_t* data, size_t size) {
  append_u64(out, size);
  out.insert(out.end(), data, data + size);
}

}  // namespace

Digest hmac_sha256(const uint8_t* key, size_t key_size, const uint8_t* data, size_t size) {
  Digest out{};
  unsigned int length = 0;
  if (HMAC(EVP_sha256(), key, static_cast<int>(key_size), data, size, out.data(), &length) ==
          nullptr ||
      length != out.size())
    throw std::runtime_error("auth: OpenSSL's HMAC failed");
  return out;
}

Key Key::load(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError("auth key " + path + ": no such file (create one with a new graph, or give "
                     "the file the other hosts use)");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%03o", static_cast<unsigned>(st.st_mode & 0777));
    throw InputError("auth key " + path + ": mode " + mode +
                     " lets others read or write it; expected 600 (chmod 600 " + path + ")");
  }
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  Digest bytes{};
  if (line.size() != 64)
    throw InputError("auth key " + path + ": expected 64 hex digits on its first line, got " +
                     std::to_string(line.size()) + " characters");
  for (size_t i = 0; i < 32; ++i) {
    const int hi = hex_value(line[2 * i]), lo = hex_value(line[2 * i + 1]);
    if (hi < 0 || lo < 0) throw InputError("auth key " + path + ": not a hex digit");
    bytes[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return Key(bytes);
}

Key Key::create(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(path, ec))
    throw InputError("auth key " + path + ": exists already (a key is never overwritten)");
  Digest bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1)
    throw std::runtime_error("auth: OpenSSL's RAND_bytes failed");
  const fs::path dir = fs::path(path).parent_path();
  if (!dir.empty() && !fs::exists(dir, ec)) {
    fs::create_directories(dir);
    fs::permissions(dir, fs::perms::owner_all, fs::perm_options::replace);
  }
  // A private temporary file (mode 0600 from its creation), written and synced, then linked to
  // its name: link() fails if the name exists, so two processes creating the graph's key at
  // once cannot overwrite each other's, and a reader never sees a partial key.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) throw std::runtime_error("auth key " + path + ": cannot create " + tmp);
  const std::string text = hex(bytes) + "\n";
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) &&
                       ::fsync(fd) == 0;
  ::close(fd);
  const bool linked = written && ::link(tmp.c_str(), path.c_str()) == 0;
  const int link_error = errno;
  ::unlink(tmp.c_str());
  if (!linked) {
    if (written && link_error == EEXIST) return load(path);  // another process made it first
    throw std::runtime_error("auth key " + path + ": cannot write it");
  }
  return Key(bytes);
}

Key Key::load_or_create(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec) ? load(path) : create(path);
}

Digest tag_of(const Key& key, const std::string& kind, const Stamp& stamp, const uint8_t* payload,
              size_t size) {
  // The fields are fed to one HMAC in turn, so a large payload (a policy) is not copied.
  std::vector<uint8_t> head;
  head.reserve(40 + kind.size() + stamp.sender.size());
  append_field(head, reinterpret_cast<const uint8_t*>(kind.data()), kind.size());
  append_field(head, reinterpret_cast<const uint8_t*>(stamp.sender.data()), stamp.sender.size());
  append_u64(head, stamp.epoch);
  append_u64(head, stamp.counter);
  append_u64(head, size);
  // One HMAC context per thread, keyed once: re-initialising it with the same key only restores
  // the key's inner and outer hash states (OpenSSL's HMAC_Init_ex with no key), where fetching
  // and keying anew cost a few microseconds, more than the HMAC of a small message.
  struct Context {
    EVP_MAC* mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
    EVP_MAC_CTX* ctx = mac ? EVP_MAC_CTX_new(mac) : nullptr;
    std::optional<Digest> key;
    ~Context() {
      EVP_MAC_CTX_free(ctx);
      EVP_MAC_free(mac);
    }
  };
  thread_local Context c;
  bool ready = c.ctx != nullptr;
  if (ready && c.key == key.bytes()) {
    ready = EVP_MAC_init(c.ctx, nullptr, 0, nullptr) == 1;
  } else if (ready) {
    char digest[] = "SHA256";
    const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string("digest", digest, 0),
                                 OSSL_PARAM_construct_end()};
    c.key.reset();
    ready = EVP_MAC_init(c.ctx, key.bytes().data(), key.bytes().size(), params) == 1;
    if (ready) c.key = key.bytes();
  }
  Digest out{};
  size_t length = 0;
  if (!ready || EVP_MAC_update(c.ctx, head.data(), head.size()) != 1 ||
      (size > 0 && EVP_MAC_update(c.ctx, payload, size) != 1) ||
      EVP_MAC_final(c.ctx, out.data(), &length, out.size()) != 1 || length != out.size())
    throw std::runtime_error("auth: OpenSSL's HMAC failed");
  return out;
}

bool tag_matches(const Key& key, const std::string& kind, const Stamp& stamp,
                 const uint8_t* payload, size_t size) {
  const Digest expected = tag_of(key, kind, stamp, payload, size);
  return CRYPTO_memcmp(expected.data(), stamp.tag.data(), expected.size()) == 0;
}

Stamp Signer::sign(const std::string& kind, const uint8_t* payload, size_t size) {
  Stamp s;
  s.sender = sender_;
  s.epoch = epoch_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s.counter = ++counter_;
  }
  s.tag = tag_of(key_, kind, s, payload, size);
  return s;
}

Verifier::Verdict Verifier::verify(const std::string& kind, const Stamp& stamp,
                                   const uint8_t* payload, size_t size) {
  if (!tag_matches(key_, kind, stamp, payload, size)) return Verdict::kBadTag;
  std::lock_guard<std::mutex> lock(mutex_);
  Newest& newest = newest_[{kind, stamp.sender}];
  if (stamp.epoch < newest.epoch) return Verdict::kStaleEpoch;
  if (stamp.epoch > newest.epoch) {
    newest = {stamp.epoch, stamp.counter, 1};
    return Verdict::kAccepted;
  }
  if (stamp.counter > newest.counter) {
    const uint64_t shift = stamp.counter - newest.counter;
    newest.seen = (shift >= kWindow ? 0 : newest.seen << shift) | 1;
    newest.counter = stamp.counter;
    return Verdict::kAccepted;
  }
  const uint64_t behind = newest.counter - stamp.counter;
  if (behind >= kWindow || (newest.seen >> behind & 1)) return Verdict::kReplayed;
  newest.seen |= uint64_t{1} << behind;
  return Verdict::kAccepted;
}

const char* Verifier::verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kAccepted:
      return "accepted";
    case Verdict::kBadTag:
      return "bad_tag";
    case Verdict::kReplayed:
      return "replayed";
    case Verdict::kStaleEpoch:
      return "stale_epoch";
  }
  return "?";
}

}  // namespace sa_rl::auth
