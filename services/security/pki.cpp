#include "services/security/pki.hpp"

#include <openssl/asn1.h>
#include <openssl/bn.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509v3.h>

#include <stdexcept>

namespace rigloop::services::security {
namespace {

void AddNameEntry(X509_NAME* name, const char* field, const std::string& value) {
  ossl::Check(X509_NAME_add_entry_by_txt(name, field, MBSTRING_UTF8,
                                         reinterpret_cast<const unsigned char*>(value.c_str()), -1,
                                         -1, 0) == 1,
              "X509_NAME_add_entry_by_txt");
}

void AddExtension(X509* certificate, X509V3_CTX* context, int nid, const char* value) {
  X509_EXTENSION* extension =
      ossl::Checked(X509V3_EXT_conf_nid(nullptr, context, nid, value), "X509V3_EXT_conf_nid");
  const int added = X509_add_ext(certificate, extension, -1);
  X509_EXTENSION_free(extension);
  ossl::Check(added == 1, "X509_add_ext");
}

std::time_t ToTime(const ASN1_TIME* time) {
  std::tm tm{};
  if (time == nullptr || ASN1_TIME_to_tm(time, &tm) != 1) return 0;
  return timegm(&tm);
}

}  // namespace

ossl::Key GenerateP256Key() { return ossl::Key(ossl::Checked(EVP_EC_gen("P-256"), "EVP_EC_gen")); }

ossl::Certificate IssueCertificate(const CertificateFields& fields, EVP_PKEY* subject_key,
                                   X509* issuer, EVP_PKEY* issuer_key) {
  ossl::Certificate certificate(ossl::Checked(X509_new(), "X509_new"));
  X509* x = certificate.get();
  ossl::Check(X509_set_version(x, 2) == 1, "X509_set_version");  // v3
  {
    std::unique_ptr<BIGNUM, ossl::Deleter<BIGNUM, BN_free>> serial(
        ossl::Checked(BN_new(), "BN_new"));
    ossl::Check(BN_rand(serial.get(), 64, BN_RAND_TOP_ONE, BN_RAND_BOTTOM_ANY) == 1, "BN_rand");
    ossl::Check(BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(x)) != nullptr,
                "BN_to_ASN1_INTEGER");
  }
  ossl::Check(ASN1_TIME_set(X509_getm_notBefore(x), fields.not_before) != nullptr, "ASN1_TIME_set");
  ossl::Check(ASN1_TIME_set(X509_getm_notAfter(x), fields.not_after) != nullptr, "ASN1_TIME_set");
  ossl::Check(X509_set_pubkey(x, subject_key) == 1, "X509_set_pubkey");
  X509_NAME* subject = X509_get_subject_name(x);
  AddNameEntry(subject, "O", fields.organisation);
  AddNameEntry(subject, "CN", fields.common_name);
  X509* signer = issuer != nullptr ? issuer : x;
  ossl::Check(X509_set_issuer_name(x, X509_get_subject_name(signer)) == 1, "X509_set_issuer_name");

  X509V3_CTX context;
  X509V3_set_ctx(&context, signer, x, nullptr, nullptr, 0);
  if (fields.certificate_authority) {
    AddExtension(x, &context, NID_basic_constraints, "critical,CA:TRUE");
    AddExtension(x, &context, NID_key_usage, "critical,digitalSignature,keyCertSign,cRLSign");
  } else {
    AddExtension(x, &context, NID_basic_constraints, "critical,CA:FALSE");
    AddExtension(x, &context, NID_key_usage, "critical,digitalSignature");
  }
  AddExtension(x, &context, NID_subject_key_identifier, "hash");
  AddExtension(x, &context, NID_authority_key_identifier, "keyid:always");
  ossl::Check(X509_sign(x, issuer_key, EVP_sha256()) > 0, "X509_sign");
  return certificate;
}

std::string CertificatePem(X509* certificate) {
  ossl::Bio out(ossl::Checked(BIO_new(BIO_s_mem()), "BIO_new"));
  ossl::Check(PEM_write_bio_X509(out.get(), certificate) == 1, "PEM_write_bio_X509");
  return ossl::BioText(out.get());
}

std::string PrivateKeyPem(EVP_PKEY* key) {
  ossl::Bio out(ossl::Checked(BIO_new(BIO_s_mem()), "BIO_new"));
  ossl::Check(PEM_write_bio_PrivateKey(out.get(), key, nullptr, nullptr, 0, nullptr, nullptr) == 1,
              "PEM_write_bio_PrivateKey");
  return ossl::BioText(out.get());
}

ossl::Certificate ReadCertificatePem(const std::string& pem, std::string* reason) {
  ossl::Bio in = ossl::ReadOnlyBio(pem);
  ossl::Certificate certificate(PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr));
  if (!certificate && reason) {
    const std::string why = ossl::DrainErrors();
    *reason = "not a PEM certificate" + (why.empty() ? std::string() : " (" + why + ")");
  }
  ERR_clear_error();
  return certificate;
}

ossl::Key ReadPrivateKeyPem(const std::string& pem, std::string* reason) {
  ossl::Bio in = ossl::ReadOnlyBio(pem);
  // An empty password, as PKI-DH passes it: an encrypted key is refused, not prompted for.
  char empty[] = "";
  ossl::Key key(PEM_read_bio_PrivateKey(in.get(), nullptr, nullptr, empty));
  if (!key && reason) {
    const std::string why = ossl::DrainErrors();
    *reason =
        "not an unencrypted PEM private key" + (why.empty() ? std::string() : " (" + why + ")");
  }
  ERR_clear_error();
  return key;
}

std::string SignSmime(const std::string& text, X509* signer, EVP_PKEY* key) {
  // Detached and streamed, as `openssl smime -sign -text` does: PKCS7_TEXT prepends the
  // text/plain header to what is signed, which PKCS7_verify(..., PKCS7_TEXT) strips again.
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  ossl::Bio content = ossl::ReadOnlyBio(text);
  ossl::Pkcs7 p7(
      ossl::Checked(PKCS7_sign(signer, key, nullptr, content.get(), flags), "PKCS7_sign"));
  ossl::Bio out(ossl::Checked(BIO_new(BIO_s_mem()), "BIO_new"));
  ossl::Check(SMIME_write_PKCS7(out.get(), p7.get(), content.get(), flags) == 1,
              "SMIME_write_PKCS7");
  return ossl::BioText(out.get());
}

bool VerifySmime(const std::string& smime, X509* ca, std::string* content, std::string* reason) {
  auto fail = [&](const std::string& why) {
    const std::string detail = ossl::DrainErrors();
    if (reason) *reason = why + (detail.empty() ? std::string() : " (" + detail + ")");
    return false;
  };
  ossl::Bio in = ossl::ReadOnlyBio(smime);
  BIO* signed_part = nullptr;
  ossl::Pkcs7 p7(SMIME_read_PKCS7(in.get(), &signed_part));
  ossl::Bio signed_content(signed_part);
  if (!p7) return fail("not an S/MIME signed document");
  if (!signed_content) return fail("not a detached S/MIME signature (no signed content)");
  ossl::Store store(ossl::Checked(X509_STORE_new(), "X509_STORE_new"));
  ossl::Check(X509_STORE_add_cert(store.get(), ca) == 1, "X509_STORE_add_cert");
  ossl::Bio out(ossl::Checked(BIO_new(BIO_s_mem()), "BIO_new"));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), signed_content.get(), out.get(), PKCS7_TEXT) !=
      1) {
    return fail("signature does not verify against the permissions CA");
  }
  if (content) *content = ossl::BioText(out.get());
  return true;
}

bool VerifyIssuedBy(X509* certificate, X509* ca, std::string* reason) {
  ossl::Store store(ossl::Checked(X509_STORE_new(), "X509_STORE_new"));
  ossl::Check(X509_STORE_add_cert(store.get(), ca) == 1, "X509_STORE_add_cert");
  ossl::StoreContext context(ossl::Checked(X509_STORE_CTX_new(), "X509_STORE_CTX_new"));
  ossl::Check(X509_STORE_CTX_init(context.get(), store.get(), certificate, nullptr) == 1,
              "X509_STORE_CTX_init");
  // The flags PKI-DH verifies a peer's certificate with.
  X509_STORE_CTX_set_flags(context.get(),
                           X509_V_FLAG_CHECK_SS_SIGNATURE | X509_V_FLAG_POLICY_CHECK);
  if (X509_verify_cert(context.get()) == 1) return true;
  if (reason) *reason = X509_verify_cert_error_string(X509_STORE_CTX_get_error(context.get()));
  ERR_clear_error();
  return false;
}

bool IsSelfSigned(X509* certificate) {
  EVP_PKEY* key = X509_get0_pubkey(certificate);
  const bool verified = key != nullptr && X509_verify(certificate, key) == 1;
  ERR_clear_error();
  return verified;
}

std::string SubjectRfc2253(X509* certificate) {
  ossl::Bio out(ossl::Checked(BIO_new(BIO_s_mem()), "BIO_new"));
  // The flags PKI-DH prints the subject with.
  X509_NAME_print_ex(out.get(), X509_get_subject_name(certificate), 0,
                     XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  return ossl::BioText(out.get());
}

std::time_t NotBefore(X509* certificate) { return ToTime(X509_get0_notBefore(certificate)); }
std::time_t NotAfter(X509* certificate) { return ToTime(X509_get0_notAfter(certificate)); }

}  // namespace rigloop::services::security
