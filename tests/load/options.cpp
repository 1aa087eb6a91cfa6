#include "load/options.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "protocol/protocol.hpp"

namespace canopy::load {

namespace {

const std::set<std::string> kValued = {"url",         "clients", "duration", "path",  "fps",
                                       "camera-rate", "width",   "height",   "sweep", "token",
                                       "report",      "plot",    "seed",     "cookie"};
const std::set<std::string> kFlags = {"verify", "reconnect", "quiet", "help"};

bool parse_double(const std::string& s, double& out) {
  if (s.empty() || s.front() == '+' || std::isspace(static_cast<unsigned char>(s.front())))
    return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(out);
}

bool parse_int(const std::string& s, long long lo, long long hi, long long& out) {
  if (s.empty() || s.front() == '+') return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && out >= lo && out <= hi;
}

// Splits argv into flag -> value; "" error on success.
std::string split(const std::vector<std::string>& args, std::map<std::string, std::string>& kv,
                  std::set<std::string>& flags) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h") {
      flags.insert("help");
      continue;
    }
    if (a.rfind("--", 0) != 0) return "unexpected argument '" + a + "' (try --help)";
    std::string name = a.substr(2), value;
    const auto eq = name.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (kFlags.count(name)) {
      if (inline_value) return "--" + name + " takes no value";
      flags.insert(name);
    } else if (kValued.count(name)) {
      if (!inline_value) {
        if (i + 1 >= args.size()) return "missing value for --" + name;
        value = args[++i];
      }
      if (kv.count(name)) return "--" + name + " given twice";
      kv[name] = value;
    } else {
      return "unknown flag '--" + name + "' (try --help)";
    }
  }
  return "";
}

std::string parse_sweep(const std::string& text, std::vector<int>& out) {
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    long long n = 0;
    if (!parse_int(item, 1, 10000, n)) return "--sweep must be a list like 1,2,4,8 (each 1..10000)";
    out.push_back(static_cast<int>(n));
  }
  if (out.empty() || text.back() == ',') return "--sweep must be a list like 1,2,4,8 (each 1..10000)";
  return "";
}

std::string parse_path(const std::string& v, Options& o) {
  if (v == "flythrough") o.path = PathKind::flythrough;
  else if (v == "orbit") o.path = PathKind::orbit;
  else if (v == "random") o.path = PathKind::random;
  else if (v.empty()) return "--path must be flythrough, orbit, random or a keyframe file";
  else {
    o.path = PathKind::file;
    o.path_file = v;
  }
  return "";
}

// A Cookie header value: name=value pairs, visible ASCII and spaces only (no CR/LF, so it
// cannot end the header), at most kMaxCookieBytes.
std::string check_cookie(const std::string& v) {
  if (v.empty() || v.find('=') == std::string::npos)
    return "--cookie must look like NAME=VALUE[; NAME2=VALUE2], got '" + v + "'";
  if (v.size() > kMaxCookieBytes)
    return "--cookie is longer than " + std::to_string(kMaxCookieBytes) + " bytes";
  for (const char c : v)
    if (c < 0x20 || c > 0x7e) return "--cookie may hold only visible ASCII characters and spaces";
  return "";
}

struct Numbers {
  const std::map<std::string, std::string>& kv;
  std::string error;
  void real(const std::string& name, double lo, double hi, double& out) {
    const auto it = kv.find(name);
    if (it == kv.end() || !error.empty()) return;
    if (!parse_double(it->second, out) || out < lo || out > hi) {
      std::ostringstream m;
      m << "--" << name << " must be a number in [" << lo << ", " << hi << "], got '" << it->second << "'";
      error = m.str();
    }
  }
  template <class T>
  void integer(const std::string& name, long long lo, long long hi, T& out) {
    const auto it = kv.find(name);
    if (it == kv.end() || !error.empty()) return;
    long long v = 0;
    if (!parse_int(it->second, lo, hi, v)) {
      error = "--" + name + " must be an integer in [" + std::to_string(lo) + ", " +
              std::to_string(hi) + "], got '" + it->second + "'";
      return;
    }
    out = static_cast<T>(v);
  }
};

std::string fill(const std::map<std::string, std::string>& kv, Options& o) {
  namespace p = canopy::protocol;
  Numbers n{kv, ""};
  n.integer("clients", 1, 10000, o.clients);
  n.real("duration", 0.1, 86400.0, o.duration_s);
  n.real("fps", p::kMinTargetFps, p::kMaxTargetFps, o.fps);
  n.real("camera-rate", 1.0, 240.0, o.camera_rate);
  n.integer("width", p::kMinSize, p::kMaxSize, o.width);
  n.integer("height", p::kMinSize, p::kMaxSize, o.height);
  n.integer("seed", 0, 9007199254740991LL, o.seed);
  if (!n.error.empty()) return n.error;
  if (kv.count("path")) {
    if (std::string e = parse_path(kv.at("path"), o); !e.empty()) return e;
  }
  if (kv.count("sweep")) {
    if (std::string e = parse_sweep(kv.at("sweep"), o.sweep); !e.empty()) return e;
  }
  if (kv.count("token")) o.token = kv.at("token");
  if (o.token.size() > p::kMaxTokenBytes) return "--token is longer than 1024 bytes";
  if (kv.count("plot")) o.plot = kv.at("plot");
  if (kv.count("cookie")) {
    o.cookie = kv.at("cookie");
    if (std::string e = check_cookie(o.cookie); !e.empty()) return e;
  }
  return "";
}

}  // namespace

bool parse_url(const std::string& text, Url& out) {
  const std::string scheme = "ws://";
  if (text.rfind(scheme, 0) != 0) return false;
  const std::string rest = text.substr(scheme.size());
  const auto slash = rest.find('/');
  const std::string authority = rest.substr(0, slash);
  out.path = slash == std::string::npos ? "/" : rest.substr(slash);
  const auto colon = authority.rfind(':');
  out.host = authority.substr(0, colon);
  out.port = 80;
  if (colon != std::string::npos) {
    long long port = 0;
    if (!parse_int(authority.substr(colon + 1), 1, 65535, port)) return false;
    out.port = static_cast<int>(port);
  }
  if (out.host.empty()) return false;
  for (char c : out.host)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-')) return false;
  return true;
}

ParseResult parse_args(const std::vector<std::string>& args) {
  ParseResult r;
  std::map<std::string, std::string> kv;
  std::set<std::string> flags;
  r.error = split(args, kv, flags);
  if (!r.error.empty()) return r;
  Options& o = r.options;
  o.help = flags.count("help") > 0;
  if (o.help) return r;
  o.verify = flags.count("verify") > 0;
  o.reconnect = flags.count("reconnect") > 0;
  o.quiet = flags.count("quiet") > 0;
  if (!kv.count("url")) return r.error = "missing --url ws://HOST:PORT/ws", r;
  if (!kv.count("report")) return r.error = "missing --report FILE.json", r;
  if (!kv.count("sweep") && !kv.count("clients")) return r.error = "missing --clients N", r;
  if (!kv.count("duration")) return r.error = "missing --duration S", r;
  o.url = kv.at("url");
  if (!parse_url(o.url, o.target))
    return r.error = "--url must look like ws://HOST:PORT/PATH, got '" + o.url + "'", r;
  o.report = kv.at("report");
  if (o.report.empty()) return r.error = "--report needs a file name", r;
  r.error = fill(kv, o);
  return r;
}

std::string to_string(PathKind kind) {
  switch (kind) {
    case PathKind::flythrough: return "flythrough";
    case PathKind::orbit: return "orbit";
    case PathKind::random: return "random";
    case PathKind::file: return "file";
  }
  return "?";
}

std::string help_text() {
  return "usage: canopy-load --url ws://HOST:PORT/ws --clients N --duration S --report FILE.json\n"
         "                   [--path flythrough|orbit|random|FILE] [--fps F] [--camera-rate R]\n"
         "                   [--width W --height H] [--verify] [--reconnect] [--sweep 1,2,4,8]\n"
         "                   [--plot FILE.png] [--token T] [--cookie C] [--seed N] [--quiet]\n"
         "Scripted camera clients (protocol canopy.v1), all in one process.\n"
         "  --url URL         server WebSocket endpoint, ws:// only\n"
         "  --clients N       concurrent sessions (1..10000)\n"
         "  --duration S      seconds per run (or per sweep step)\n"
         "  --path P          camera script: flythrough (thesis test drive, default), orbit,\n"
         "                    random (seeded random walk) or a JSON keyframe file\n"
         "  --fps F           target frames/s sent in settings (default 30)\n"
         "  --camera-rate R   camera messages/s per client (default: F)\n"
         "  --width/--height  frame size in hello (default 800x600)\n"
         "  --verify          decode every JPEG and check its size\n"
         "  --reconnect       a dropped client reconnects with backoff (drops are not errors)\n"
         "  --sweep LIST      one step per client count; capacity table + PNG plot\n"
         "  --plot FILE       PNG for --sweep (default: REPORT-capacity.png)\n"
         "  --token T         access token (URL query and hello)\n"
         "  --cookie C        Cookie header of every handshake, as a browser sends after GET /\n"
         "                    (e.g. a load balancer's route: canopy_route=abc)\n"
         "  --seed N          base seed; client i uses seed N+i and its own phase (default 1)\n"
         "  --report FILE     JSON report (required)\n"
         "  --quiet           no progress line\n"
         "exit codes: 0 ok, 1 a client saw an error or no frames, 2 usage, 3 io\n";
}

}  // namespace canopy::load
