// RAII owners of the OpenSSL handles the security code uses, and the one helper that turns a
// failed OpenSSL call into an exception naming the function and OpenSSL's own reason. Only the
// .cpp files of services/security include this header: OpenSSL stays out of every other header.
#pragma once

#include <openssl/bio.h>
#include <openssl/evp.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <memory>
#include <string>

namespace rigloop::services::security::ossl {

template <class T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* handle) const { Free(handle); }
};

using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Certificate = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreContext = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

// OpenSSL's queued errors as one line ("" when there are none); clears the queue.
std::string DrainErrors();

// @throws std::runtime_error "<function> failed: <OpenSSL's reason>" unless `ok`.
void Check(bool ok, const char* function);

// `handle` itself, or throws as Check does when it is null.
template <class T>
T* Checked(T* handle, const char* function) {
  Check(handle != nullptr, function);
  return handle;
}

// A read-only memory BIO over `data`, valid while `data` lives.
Bio ReadOnlyBio(const std::string& data);
// Everything written to a memory BIO, as a string.
std::string BioText(BIO* bio);

}  // namespace rigloop::services::security::ossl
