#include "pipeline/driver.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/hash.h"
#include "handrig/core/log.h"
#include "handrig/core/threads.h"
#include "pipeline/manifest.h"
#include "pipeline/stages.h"

namespace handrig {

namespace fs = std::filesystem;

namespace {

std::string NowIso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string NewRunId() {
  std::random_device device;
  return NowIso() + "-" + Hasher().Add(std::to_string(device()) + std::to_string(getpid())).hex();
}

// CPU seconds (user + system) of handrig's threads and of the programs it ran and waited for.
double CpuSeconds() {
  rusage self{}, children{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &children);
  const auto seconds = [](const timeval& t) { return t.tv_sec + t.tv_usec * 1e-6; };
  return seconds(self.ru_utime) + seconds(self.ru_stime) + seconds(children.ru_utime) +
         seconds(children.ru_stime);
}

double PeakRssMb() {
  rusage self{}, children{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &children);
  return std::max(self.ru_maxrss, children.ru_maxrss) / 1024.0;
}

// Holds WS/.lock for the lifetime of a run so two runs never write one workspace.
class WorkspaceLock {
 public:
  explicit WorkspaceLock(const fs::path& workspace) {
    fd_ = open((workspace / ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0 || flock(fd_, LOCK_EX | LOCK_NB) != 0)
      throw InputError("the workspace " + workspace.string() + " is in use by another handrig run",
                       "two runs cannot write one workspace", "wait for the other run to finish");
  }
  ~WorkspaceLock() { close(fd_); }

 private:
  int fd_ = -1;
};

bool IsLocked(const fs::path& workspace) {
  const int fd = open((workspace / ".lock").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool locked = flock(fd, LOCK_SH | LOCK_NB) != 0;
  close(fd);
  return locked;
}

// The state a run works with: manifest, effective config, fingerprints.
class Session {
 public:
  enum class Mode { kCreate, kWrite, kReadOnly };

  Session(const StageTable& stages, const DriverOptions& options, Mode mode)
      : stages_(stages), root_(fs::absolute(options.workspace)) {
    if (mode != Mode::kCreate && !fs::exists(root_ / "manifest.json"))
      throw InputError(
          "no handrig workspace at " + root_.string(), "it has no manifest.json",
          "run `handrig run-pipeline PHOTOS -w " + options.workspace.string() + "` first");
    if (mode != Mode::kReadOnly) {
      fs::create_directories(root_ / "logs");
      lock_.emplace(root_);
    }
    manifest_ = Manifest::Load(root_);
    LoadConfig(options);
    if (!options.photos_dir.empty()) manifest_.photos_dir = fs::absolute(options.photos_dir);
    threads_ = NumThreads();
  }

  const fs::path& root() const { return root_; }
  Manifest& manifest() { return manifest_; }
  Config& config() { return config_; }

  std::string Fingerprint(const StageDef& stage) {
    if (auto it = fingerprints_.find(stage.name); it != fingerprints_.end()) return it->second;
    Hasher h;
    h.Add(stage.name).Add(std::to_string(stage.version));
    h.Add(CanonicalText(config_.SectionFields(stage.name)));
    for (const std::string& input : stage.inputs)
      h.Add(input).Add(Fingerprint(*stages_.Find(input)));
    if (stage.reads_photos) h.Add(PhotoListing());
    return fingerprints_[stage.name] = h.hex();
  }

  // Empty when up to date, else why not.
  std::string StaleReason(const StageDef& stage) {
    const StageRecord* r = manifest_.Find(stage.name);
    if (!r) return "not run";
    if (r->status == StageStatus::kFailed) return "failed";
    if (r->status == StageStatus::kRunning) return "interrupted";
    if (r->fingerprint != Fingerprint(stage)) return "options or inputs changed";
    for (const std::string& input : stage.inputs) {
      const StageRecord* in = manifest_.Find(input);
      const auto seen = r->input_runs.find(input);
      if (!in || seen == r->input_runs.end() || seen->second != in->run_id)
        return input + " was re-run since";
    }
    for (const std::string& output : r->outputs)
      if (!fs::exists(root_ / output)) return "output " + output + " is missing";
    return {};
  }

  int Run(const StageDef& stage);

 private:
  void LoadConfig(const DriverOptions& options) {
    if (fs::exists(root_ / "config.yaml"))
      LoadConfigFile(root_ / "config.yaml", &config_, UnknownKeys::kWarn);
    if (!options.config_file.empty()) LoadConfigFile(options.config_file, &config_);
    for (const std::string& a : options.assignments) ApplyAssignment(a, &config_);
    config_.Check();
  }

  // What a stage that reads the photos depends on: their names, sizes and times. When the folder
  // is gone, the listing recorded when they were last read successfully stands in for it.
  std::string PhotoListing() {
    const fs::path& dir = manifest_.photos_dir;
    if (dir.empty() || !fs::is_directory(dir)) {
      if (!manifest_.photos_listing.empty()) {
        spdlog::warn("the photos folder {} is gone; using the photos ingested before",
                     dir.string());
        return manifest_.photos_listing;
      }
      return "missing";
    }
    std::vector<std::string> entries;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (!e.is_regular_file()) continue;
      const auto mtime = e.last_write_time().time_since_epoch().count();
      entries.push_back(e.path().filename().string() + ":" + std::to_string(e.file_size()) + ":" +
                        std::to_string(mtime));
    }
    std::sort(entries.begin(), entries.end());
    Hasher h;
    h.Add(dir.string());
    for (const auto& e : entries) h.Add(e);
    return h.hex();
  }

  const StageTable& stages_;
  fs::path root_;
  std::optional<WorkspaceLock> lock_;
  Manifest manifest_;
  Config config_;
  std::map<std::string, std::string> fingerprints_;
  int threads_ = 1;
};

// Moves each declared output from the stage's temp folder into the workspace.
void MoveOutputs(const StageDef& stage, const fs::path& tmp, const fs::path& root) {
  for (const std::string& output : stage.outputs)
    if (!fs::exists(tmp / output))
      throw InternalError("stage " + stage.name + " did not write its output " + output);
  const fs::path old = tmp.parent_path() / (stage.name + ".old");
  fs::remove_all(old);
  for (const std::string& output : stage.outputs) {
    const fs::path target = root / output;
    fs::create_directories(target.parent_path());
    if (fs::exists(target)) {
      fs::create_directories((old / output).parent_path());
      fs::rename(target, old / output);
    }
    fs::rename(tmp / output, target);
  }
  fs::remove_all(old);
}

void PrintFailure(const StageDef& stage, const Error& e, const fs::path& log_file) {
  spdlog::error("stage {} failed: {}", stage.name, e.what());
  if (!e.why().empty()) spdlog::error("  why: {}", e.why());
  if (!e.hint().empty()) spdlog::error("  what to do: {}", e.hint());
  spdlog::error("  log: {}", log_file.string());
}

int Session::Run(const StageDef& stage) {
  const fs::path tmp = root_ / ".tmp" / stage.name;
  const fs::path log_file = root_ / "logs" / (stage.name + ".log");
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  // The effective config is kept once a stage runs with it (not when a command is refused).
  WriteFileAtomic(root_ / "config.yaml", DumpConfig(config_));

  StageRecord record;
  record.status = StageStatus::kRunning;
  record.started = NowIso();
  record.run_id = NewRunId();
  for (const std::string& input : stage.inputs)
    record.input_runs[input] = manifest_.Find(input)->run_id;
  manifest_.stages[stage.name] = record;
  manifest_.Save(root_);

  ScopedLogFile log(log_file);
  spdlog::debug("=== stage {} (fingerprint {}) started {}", stage.name, Fingerprint(stage),
                record.started);
  StageContext ctx{root_,    tmp,      log_file,          manifest_.photos_dir,
                   &config_, threads_, Fingerprint(stage)};
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  int exit_code = 0;
  try {
    StageResult result = stage.run(ctx);
    SyncFileSystem(tmp);  // once for all outputs, before the manifest says they are there
    MoveOutputs(stage, tmp, root_);
    record.status = StageStatus::kDone;
    if (stage.reads_photos) manifest_.photos_listing = PhotoListing();
    record.fingerprint = Fingerprint(stage);
    record.outputs = stage.outputs;
    record.summary = std::move(result.summary);
    record.duration_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    record.peak_rss_mb = PeakRssMb();
    spdlog::info("{:<11} ran     {:6.1f} s  {}", stage.name, record.duration_s, result.line);
  } catch (const Error& e) {
    PrintFailure(stage, e, log_file);
    record.status = StageStatus::kFailed;
    record.error = e.what();
    exit_code = dynamic_cast<const InputError*>(&e) ? 2 : 3;
  } catch (const std::exception& e) {
    PrintFailure(stage,
                 Error(e.what(), "", "this is a bug in handrig; please report it with the log"),
                 log_file);
    record.status = StageStatus::kFailed;
    record.error = e.what();
    exit_code = 3;
  }
  if (record.status != StageStatus::kDone)
    record.duration_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  record.cpu_s = CpuSeconds() - cpu_start;
  manifest_.stages[stage.name] = record;
  manifest_.Save(root_);
  fs::remove_all(tmp);
  return exit_code;
}

// A compact rendering of a stage summary's scalar entries: "images=24 cameras=1".
std::string SummaryLine(const nlohmann::json& summary) {
  std::string out;
  for (const auto& [key, value] : summary.items()) {
    if (value.is_structured()) continue;
    std::string text = value.is_number_float() ? FormatDouble(value.get<double>()) : value.dump();
    if (text.size() > 12 && value.is_number_float())
      text = fmt::format("{:.3g}", value.get<double>());
    out += (out.empty() ? "" : " ") + key + "=" + text;
  }
  return out;
}

int StageIndex(const StageTable& stages, const std::string& name, const char* flag) {
  const int i = stages.Index(name);
  if (i < 0)
    throw InputError(std::string(flag) + ": unknown stage '" + name + "'",
                     "stages: " + stages.Names());
  return i;
}

}  // namespace

int RunPipeline(const StageTable& table, const DriverOptions& options) {
  SetNumThreads(options.threads);
  const auto& stages = table.all();
  const int last = static_cast<int>(stages.size()) - 1;
  const int from = options.from.empty() ? last + 1 : StageIndex(table, options.from, "--from");
  const int to = options.to.empty() ? last : StageIndex(table, options.to, "--to");
  if (!options.photos_dir.empty() && !fs::is_directory(options.photos_dir))
    throw InputError("photo folder " + options.photos_dir.string() + " not found",
                     fs::exists(options.photos_dir) ? "it is not a folder" : "it does not exist",
                     "give the folder that holds the photos");
  Session session(table, options, Session::Mode::kCreate);
  if (session.manifest().photos_dir.empty())
    throw InputError("no photos folder given", "the workspace has not ingested any photos yet",
                     "handrig run-pipeline PHOTOS_DIR -w WS");
  const auto start = std::chrono::steady_clock::now();
  // A stage that is not implemented yet is skipped, and so is every stage that needs it; the
  // stages that do not depend on it still run.
  std::set<std::string> not_implemented, waiting;
  std::vector<std::string> waiting_in_order;
  for (int i = 0; i <= to; ++i) {
    const StageDef& stage = stages[i];
    if (!stage.run) {
      not_implemented.insert(stage.name);
      continue;
    }
    if (std::any_of(stage.inputs.begin(), stage.inputs.end(), [&](const std::string& in) {
          return not_implemented.count(in) || waiting.count(in);
        })) {
      waiting.insert(stage.name);
      waiting_in_order.push_back(stage.name);
      continue;
    }
    const std::string reason = i >= from ? "forced" : session.StaleReason(stage);
    if (reason.empty()) {
      const StageRecord* r = session.manifest().Find(stage.name);
      spdlog::info("{:<11} cached  {:6.1f} s  (up to date)", stage.name, r->duration_s);
      continue;
    }
    spdlog::debug("running {}: {}", stage.name, reason);
    if (const int rc = session.Run(stage); rc != 0) return rc;
  }
  for (const StageDef& stage : stages)
    if (not_implemented.count(stage.name))
      spdlog::warn("stage {} is not implemented yet", stage.name);
  if (!waiting.empty())
    spdlog::warn("not run, since they need a stage that is not implemented yet: {}",
                 fmt::format("{}", fmt::join(waiting_in_order, ", ")));
  spdlog::info("done in {:.1f} s; workspace {}",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
               session.root().string());
  return 0;
}

int RunSingleStage(const StageTable& table, const std::string& name, const DriverOptions& options) {
  SetNumThreads(options.threads);
  const StageDef& stage = table.all()[StageIndex(table, name, "run-stage")];
  if (!stage.run)
    throw InputError("stage " + name + " is not implemented yet", "", "see `handrig status`");
  Session session(table, options, Session::Mode::kWrite);
  // Every stage it depends on, directly or not, must be up to date.
  for (const StageDef& other : table.all()) {
    if (!table.DependsOn(stage, other)) continue;
    const std::string reason = session.StaleReason(other);
    if (!reason.empty())
      throw InputError("cannot run " + name + " alone: it needs " + other.name + ", which is " +
                           (reason == "not run" ? "not run yet" : "stale (" + reason + ")"),
                       "",
                       "run `handrig run-pipeline -w " + options.workspace.string() + " --to " +
                           name + "` instead");
  }
  return session.Run(stage);
}

int PrintStatus(const StageTable& table, const fs::path& workspace) {
  DriverOptions options;
  options.workspace = workspace;
  Session session(table, options, Session::Mode::kReadOnly);
  const bool running = IsLocked(workspace);
  std::printf("workspace  %s%s\nphotos     %s\n\n", session.root().c_str(),
              running ? "  (a run is in progress)" : "", session.manifest().photos_dir.c_str());
  std::printf("%-12s %-18s %9s  %s\n", "stage", "status", "time", "summary / reason");
  for (const StageDef& stage : table.all()) {
    const StageRecord* r = session.manifest().Find(stage.name);
    std::string status, detail;
    if (!stage.run) {
      status = "not implemented";
    } else if (const std::string reason = session.StaleReason(stage); reason.empty()) {
      status = "done";
      detail = SummaryLine(r->summary);
    } else if (reason == "failed") {
      status = "failed";
      detail = r->error;
    } else if (reason == "interrupted") {
      status = running ? "running" : "interrupted";
    } else if (reason == "not run") {
      status = "not run";
    } else {
      status = "stale";
      detail = reason;
    }
    const std::string time = r && status != "not run" ? fmt::format("{:.1f} s", r->duration_s) : "";
    std::printf("%-12s %-18s %9s  %s\n", stage.name.c_str(), status.c_str(), time.c_str(),
                detail.c_str());
  }
  return 0;
}

}  // namespace handrig
