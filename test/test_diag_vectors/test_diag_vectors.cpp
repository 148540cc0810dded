// Diag protocol v1 vectors (tests/diag/vectors/protocol_v1.txt, written from
// docs/diag-protocol.md) through the firmware's own formatter and request parser.
//
// Each "line" vector is built with cc::diag::LineBuilder and must equal the spec's line;
// the checksum of the expected line is computed here from the spec's rule (XOR of the
// bytes between '$' and '*', two upper-case hex digits), never taken from firmware output.
// Each "request" vector goes byte by byte through cc::diag::RequestParser.
// The host parser reads the same file in tests/diag/test_diag_vectors.py.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "diag_format.h"
#include "diag_request.h"

using namespace cc::diag;

namespace {

std::string vectorsPath() {
  const char* env = std::getenv("CC_DIAG_VECTORS");
  if (env != nullptr && *env != '\0') return env;
  // <repo>/test/test_diag_vectors/this.cpp -> <repo>/tests/diag/vectors/protocol_v1.txt
  // (a relative __FILE__, or none at all, means: relative to the working directory)
  std::string here = std::string("/") + __FILE__;
  const size_t cut = here.rfind("/test/test_diag_vectors/");
  std::string root = cut == std::string::npos || cut == 0 ? std::string(".") : here.substr(1, cut - 1);
  return root + "/tests/diag/vectors/protocol_v1.txt";
}

std::vector<std::string> readLines() {
  std::ifstream in(vectorsPath());
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

uint8_t xorOf(const std::string& s) {
  uint8_t x = 0;
  for (char c : s) x = static_cast<uint8_t>(x ^ static_cast<uint8_t>(c));
  return x;
}

std::string hex2(uint8_t v, bool upper) {
  char buf[3];
  std::snprintf(buf, sizeof buf, upper ? "%02X" : "%02x", v);
  return buf;
}

// Replaces a trailing "*HH" / "*hh" / "*XX" by the checksum of what lies between the
// start character ('$' or '?') and the '*'.
std::string withChecksum(const std::string& text) {
  const size_t star = text.rfind('*');
  if (star == std::string::npos || text.size() - star != 3) return text;
  const std::string marker = text.substr(star + 1);
  if (marker != "HH" && marker != "hh" && marker != "XX") return text;
  const uint8_t sum = xorOf(text.substr(1, star - 1));
  if (marker == "HH") return text.substr(0, star + 1) + hex2(sum, true);
  if (marker == "hh") return text.substr(0, star + 1) + hex2(sum, false);
  return text.substr(0, star + 1) + hex2(static_cast<uint8_t>(sum ^ 0xFF), true);
}

std::string unescape(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 3 < s.size() && s[i + 1] == 'x') {
      out.push_back(static_cast<char>(std::strtoul(s.substr(i + 2, 2).c_str(), nullptr, 16)));
      i += 3;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

const FlashStr* F(const std::string& s) { return reinterpret_cast<const FlashStr*>(s.c_str()); }

struct LineVector {
  std::string name;
  std::vector<std::vector<std::string>> calls;  // tokens per call
  std::string expect;
};

struct RequestVector {
  std::string name;
  std::string kind;
  int arg;
  std::string text;
};

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

void load(std::vector<LineVector>& lines, std::vector<RequestVector>& requests) {
  LineVector* cur = nullptr;
  for (const std::string& raw : readLines()) {
    if (raw.empty() || raw[0] == '#') continue;
    std::vector<std::string> t = tokens(raw);
    if (t.empty()) continue;
    if (t[0] == "line") {
      lines.push_back(LineVector{t.at(1), {}, ""});
      cur = &lines.back();
    } else if (t[0] == "expect") {
      ASSERT_NE(cur, nullptr);
      cur->expect = withChecksum(raw.substr(7)) + "\r\n";
      cur = nullptr;
    } else if (t[0] == "request") {
      RequestVector r{t.at(1), t.at(2), -1, t.back()};
      if (t.size() == 5) r.arg = std::atoi(t[3].c_str());
      r.text = withChecksum(r.text);
      requests.push_back(r);
    } else if (t[0] == "refuse" || t[0] == "value") {
      // host-side checks only
    } else {
      ASSERT_NE(cur, nullptr) << raw;
      cur->calls.push_back(t);
    }
  }
}

std::string build(const LineVector& v) {
  std::vector<uint8_t> ring(kMaxLine + 16);
  LineBuilder b(ring.data(), ring.size(), 0, ring.size());
  std::vector<std::string> keep;  // FlashStr pointers must outlive the calls
  keep.reserve(v.calls.size() * 2);
  for (const std::vector<std::string>& c : v.calls) {
    const std::string& op = c.at(0);
    if (op == "begin") {
      keep.push_back(c.at(1));
      b.begin(F(keep.back()), static_cast<uint16_t>(std::strtoul(c.at(2).c_str(), nullptr, 10)),
              static_cast<uint32_t>(std::strtoul(c.at(3).c_str(), nullptr, 10)));
      continue;
    }
    keep.push_back(c.at(1));
    b.key(F(keep.back()));
    const std::string& arg = c.at(2);
    if (op == "u32") {
      b.u32(static_cast<uint32_t>(std::strtoul(arg.c_str(), nullptr, 10)));
    } else if (op == "i32") {
      b.i32(static_cast<int32_t>(std::strtol(arg.c_str(), nullptr, 10)));
    } else if (op == "real") {
      b.real(std::strtof(arg.c_str(), nullptr), kRealDecimals);
    } else if (op == "hex") {
      b.hex(static_cast<uint32_t>(std::strtoul(arg.c_str(), nullptr, 16)),
            static_cast<uint8_t>(std::atoi(c.at(3).c_str())));
    } else if (op == "text") {
      keep.push_back(unescape(arg));
      b.text(keep.back().c_str());
    } else {
      ADD_FAILURE() << v.name << ": unknown call " << op;
    }
  }
  const size_t n = b.finish();
  EXPECT_GT(n, 0u) << v.name << ": line did not fit";
  return std::string(reinterpret_cast<const char*>(ring.data()), n);
}

const char* kindName(RequestKind k) {
  switch (k) {
    case RequestKind::None: return "None";
    case RequestKind::Identify: return "Identify";
    case RequestKind::Status: return "Status";
    case RequestKind::SetRate: return "SetRate";
    case RequestKind::Unknown: return "Unknown";
    case RequestKind::BadArg: return "BadArg";
    case RequestKind::BadChecksum: return "BadChecksum";
    case RequestKind::Overflow: return "Overflow";
  }
  return "?";
}

}  // namespace

TEST(SpecVectors, FileIsThere) {
  std::vector<LineVector> lines;
  std::vector<RequestVector> requests;
  load(lines, requests);
  EXPECT_GE(lines.size(), 5u) << "no line vectors read from " << vectorsPath();
  EXPECT_GE(requests.size(), 5u) << "no request vectors read from " << vectorsPath();
}

TEST(SpecVectors, FormatterWritesTheSpecLines) {
  std::vector<LineVector> lines;
  std::vector<RequestVector> requests;
  load(lines, requests);
  for (const LineVector& v : lines) {
    ASSERT_FALSE(v.expect.empty()) << v.name << ": no expect line";
    EXPECT_EQ(build(v), v.expect) << "vector " << v.name;
  }
}

TEST(SpecVectors, RequestParserClassifiesTheSpecRequests) {
  std::vector<LineVector> lines;
  std::vector<RequestVector> requests;
  load(lines, requests);
  for (const RequestVector& r : requests) {
    RequestParser p;
    Request got{RequestKind::None, 0};
    const std::string bytes = r.text + "\r\n";
    for (char c : bytes) {
      Request q = p.feed(static_cast<uint8_t>(c));
      if (q.kind != RequestKind::None) got = q;
    }
    EXPECT_STREQ(kindName(got.kind), r.kind.c_str()) << "request " << r.name << ": " << r.text;
    if (r.arg >= 0) {
      EXPECT_EQ(static_cast<int>(got.arg), r.arg) << "request " << r.name;
    }
  }
}
