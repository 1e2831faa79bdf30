// The download of the MakeHuman assets (docs/ASSETS.md): libcurl transfers, one easy handle per
// worker thread (libcurl's thread-safety rule), Git LFS pointers followed, every file checked
// against its SHA-256 before it is written.
#include <curl/curl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "io/asset_download.h"

namespace bodyshape::asset_detail {

namespace fs = std::filesystem;

namespace {

void curl_init_once() {
  static std::once_flag flag;
  std::call_once(flag, [] {
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) throw Error("curl_global_init failed");
  });
}

struct CurlHandle {
  CURL* h = curl_easy_init();
  ~CurlHandle() {
    if (h) curl_easy_cleanup(h);
  }
};

// URL from a template: {repo}, {commit} and {path} replaced, repository and path escaped per
// '/'-separated segment (the separators stay).
std::string build_url(CURL* h, const std::string& tmpl, const ManifestEntry& e) {
  auto escape_segments = [h](const std::string& p) {
    std::string out;
    size_t start = 0;
    while (true) {
      const size_t end = p.find('/', start);
      const std::string seg = p.substr(start, end == std::string::npos ? end : end - start);
      char* esc = curl_easy_escape(h, seg.c_str(), int(seg.size()));
      if (!esc) throw Error("curl_easy_escape failed");
      out += esc;
      curl_free(esc);
      if (end == std::string::npos) break;
      out += '/';
      start = end + 1;
    }
    return out;
  };
  std::string url = tmpl;
  auto replace = [&url](std::string_view key, const std::string& value) {
    for (size_t pos; (pos = url.find(key)) != std::string::npos;)
      url.replace(pos, key.size(), value);
  };
  replace("{repo}", escape_segments(e.repo));
  replace("{commit}", e.commit);
  replace("{path}", escape_segments(e.repo_path));
  return url;
}

// The limit guards against a misconfigured mirror streaming forever; the largest asset is 2 MB.
constexpr size_t kMaxFileBytes = size_t(512) << 20;

size_t append_body(char* data, size_t size, size_t nmemb, void* user) {
  auto* body = static_cast<std::string*>(user);
  const size_t n = size * nmemb;
  if (body->size() + n > kMaxFileBytes) return 0;  // makes curl fail with CURLE_WRITE_ERROR
  body->append(data, n);
  return n;
}

struct FetchResult {
  std::string body;
  CURLcode code = CURLE_OK;
  long status = 0;     // HTTP status; 0 for file://
  std::string why;     // curl's reason or "HTTP 404"; empty on success
  bool fatal = false;  // the transport is broken: stop all downloads
};

bool transient(CURLcode c) {
  return c == CURLE_RECV_ERROR || c == CURLE_SEND_ERROR || c == CURLE_PARTIAL_FILE ||
         c == CURLE_GOT_NOTHING || c == CURLE_HTTP2 || c == CURLE_HTTP2_STREAM;
}

FetchResult fetch(CURL* h, const std::string& url, const AssetsOptions& o) {
  FetchResult r;
  for (int attempt = 1; attempt <= std::max(1, o.attempts); ++attempt) {
    r = FetchResult{};
    char errbuf[CURL_ERROR_SIZE] = {0};
    curl_easy_reset(h);
    curl_easy_setopt(h, CURLOPT_URL, url.c_str());
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);  // required with threads
    curl_easy_setopt(h, CURLOPT_FOLLOWLOCATION, 1L);
    curl_easy_setopt(h, CURLOPT_MAXREDIRS, 5L);
    curl_easy_setopt(h, CURLOPT_PROTOCOLS_STR, "http,https,file");
    curl_easy_setopt(h, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(h, CURLOPT_USERAGENT, "bodyshape/" BODYSHAPE_VERSION);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT, o.connect_timeout_s);
    curl_easy_setopt(h, CURLOPT_LOW_SPEED_LIMIT, 1L);
    curl_easy_setopt(h, CURLOPT_LOW_SPEED_TIME, o.stall_timeout_s);
    curl_easy_setopt(h, CURLOPT_ERRORBUFFER, errbuf);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, append_body);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &r.body);
    r.code = curl_easy_perform(h);
    if (r.code != CURLE_OK) {
      r.why = curl_easy_strerror(r.code);
      if (errbuf[0] && std::string_view(errbuf) != r.why) r.why += std::string(" (") + errbuf + ")";
      // A missing file on a file:// mirror is a per-file failure like HTTP 404; anything else
      // means the network or the server is unusable, so the remaining files are not tried.
      r.fatal = r.code != CURLE_FILE_COULDNT_READ_FILE && r.code != CURLE_WRITE_ERROR;
      if (transient(r.code) && attempt < o.attempts) {
        std::this_thread::sleep_for(std::chrono::milliseconds(500 * attempt));
        continue;
      }
      return r;
    }
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &r.status);
    if (r.status != 0 && (r.status < 200 || r.status >= 300)) {
      r.why = "HTTP " + std::to_string(r.status);
      if ((r.status >= 500 || r.status == 429) && attempt < o.attempts) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1000 * attempt));
        continue;
      }
    }
    return r;
  }
  return r;
}

}  // namespace

DownloadReport download(const std::vector<const ManifestEntry*>& todo,
                        const std::unordered_map<std::string, std::string>& expected,
                        const fs::path& cache, const AssetsOptions& o) {
  curl_init_once();
  DownloadReport report;
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;  // guards report and progress
  AssetsProgress progress{AssetsProgress::Stage::Download, 0, todo.size(), 0, 0, {}};

  auto work = [&] {
    CurlHandle curl;
    if (!curl.h) {
      std::lock_guard<std::mutex> lock(mutex);
      report.fatal = "curl_easy_init failed";
      stop = true;
      return;
    }
    while (!stop) {
      const size_t i = next++;
      if (i >= todo.size()) return;
      const ManifestEntry& e = *todo[i];
      std::string url = build_url(curl.h, o.url_template, e);
      FetchResult r = fetch(curl.h, url, o);
      // A Git LFS file: the repository (and GitHub's raw URL) holds only a pointer to the
      // content; fetch the content from the LFS URL.
      constexpr std::string_view kLfs = "version https://git-lfs";
      if (r.why.empty() && std::string_view(r.body).substr(0, kLfs.size()) == kLfs) {
        url = build_url(curl.h, o.lfs_url_template, e);
        r = fetch(curl.h, url, o);
      }
      std::string failure;
      if (!r.why.empty()) {
        failure = r.why + " (" + url + ")";
      } else {
        const std::string& want = expected.at(e.local_path);
        const std::string got = sha256_bytes(r.body);
        if (got != want) {
          failure = "checksum mismatch: SHA-256 " + got + ", expected " + want + " (" + url + ")";
        } else {
          try {
            write_text_atomic(cache / e.local_path, r.body);
          } catch (const std::exception& ex) {
            failure = ex.what();
          }
        }
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (failure.empty()) {
        ++report.files;
        report.bytes += r.body.size();
      } else if (r.fatal) {
        if (report.fatal.empty()) report.fatal = e.local_path + ": " + failure;
        stop = true;
      } else {
        report.failures.push_back(e.local_path + ": " + failure);
      }
      ++progress.files_done;
      progress.bytes_done += r.body.size();
      progress.file = e.local_path;
      if (o.progress) {
        try {
          o.progress(progress);
        } catch (...) {
          // An exception must not escape a worker thread; progress is only a report.
        }
      }
    }
  };
  // An exception must not escape a thread (std::terminate): it stops the download instead.
  auto worker = [&] {
    try {
      work();
    } catch (const std::exception& ex) {
      std::lock_guard<std::mutex> lock(mutex);
      if (report.fatal.empty()) report.fatal = ex.what();
      stop = true;
    }
  };
  const int threads = std::clamp(o.download_threads, 1, int(std::max<size_t>(1, todo.size())));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  report.not_attempted = todo.size() - std::min(todo.size(), progress.files_done);
  std::sort(report.failures.begin(), report.failures.end());
  return report;
}

}  // namespace bodyshape::asset_detail
