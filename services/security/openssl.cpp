#include "services/security/openssl.hpp"

#include <openssl/err.h>

#include <stdexcept>

namespace rigloop::services::security::ossl {

std::string DrainErrors() {
  std::string text;
  while (const unsigned long code = ERR_get_error()) {
    char line[256];
    ERR_error_string_n(code, line, sizeof line);
    if (!text.empty()) text += "; ";
    text += line;
  }
  return text;
}

void Check(bool ok, const char* function) {
  if (ok) return;
  const std::string reason = DrainErrors();
  throw std::runtime_error(std::string(function) + " failed" +
                           (reason.empty() ? std::string() : ": " + reason));
}

Bio ReadOnlyBio(const std::string& data) {
  return Bio(
      Checked(BIO_new_mem_buf(data.data(), static_cast<int>(data.size())), "BIO_new_mem_buf"));
}

std::string BioText(BIO* bio) {
  char* data = nullptr;
  const long size = BIO_get_mem_data(bio, &data);
  return size > 0 ? std::string(data, static_cast<std::size_t>(size)) : std::string();
}

}  // namespace rigloop::services::security::ossl
