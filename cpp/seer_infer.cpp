// seer_infer: run an exported seer model (TorchScript, with meta.json inside) from C++.
//
//   seer_infer MODEL.pt INPUT.pt [--device cpu|cuda] [--threads N] [--out LOGITS.pt]
//   seer_infer MODEL.pt --batch B --time T [--device cuda] [--repeat N] [--cuda-graph]
//
// INPUT.pt holds one float32 tensor (B, T, F) of raw features, written in Python with
// torch.save(x, "INPUT.pt"); the features are those in meta.json, in its order. It
// prints each window's majority-vote intent and its per-frame intents, and with --out
// writes the logits (B, T, C) for Python's torch.load. With --repeat it times N calls,
// host-to-device and back included, and prints the median and mean latency.
#include <torch/script.h>
#include <torch/torch.h>

#ifdef SEER_WITH_CUDA
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

struct Options {
  std::string model;
  std::string input;
  std::string out;
  std::string device = "cpu";
  int threads = 0;
  int repeat = 0;
  int64_t batch = 0;
  int64_t time = 0;
  bool cuda_graph = false;
};

[[noreturn]] void usage(const std::string& problem) {
  std::cerr << "error: " << problem << "\n"
            << "usage: seer_infer MODEL.pt (INPUT.pt | --batch B --time T) [--device cpu|cuda]\n"
            << "       [--threads N] [--out LOGITS.pt] [--repeat N] [--cuda-graph]\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--device") o.device = value();
    else if (a == "--threads") o.threads = std::stoi(value());
    else if (a == "--out") o.out = value();
    else if (a == "--repeat") o.repeat = std::stoi(value());
    else if (a == "--batch") o.batch = std::stoll(value());
    else if (a == "--time") o.time = std::stoll(value());
    else if (a == "--cuda-graph") o.cuda_graph = true;
    else if (a.rfind("--", 0) == 0) usage("unknown option " + a);
    else positional.push_back(a);
  }
  if (positional.empty()) usage("no model given");
  o.model = positional[0];
  if (positional.size() > 1) o.input = positional[1];
  if (o.input.empty() && (o.batch < 1 || o.time < 1)) usage("give INPUT.pt or --batch and --time");
  if (o.device != "cpu" && o.device != "cuda") usage("--device must be cpu or cuda");
  return o;
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// The string items of meta.json's array `key` (meta.json is written by seer.export with
// plain names, so a JSON library is not needed for this much).
std::vector<std::string> json_string_array(const std::string& json, const std::string& key) {
  std::vector<std::string> items;
  auto at = json.find("\"" + key + "\"");
  if (at == std::string::npos) return items;
  auto open = json.find('[', at), close = json.find(']', at);
  for (auto q = json.find('"', open); q != std::string::npos && q < close;) {
    auto end = json.find('"', q + 1);
    items.push_back(json.substr(q + 1, end - q - 1));
    q = json.find('"', end + 1);
  }
  return items;
}

// The most frequent class of each row of `frames` (B, T); ties go to the lower class, as
// in seer.metrics.majority_vote.
std::vector<int64_t> majority_vote(const torch::Tensor& frames, int64_t classes) {
  auto counts = torch::zeros({frames.size(0), classes}, torch::kLong);
  counts.scatter_add_(1, frames, torch::ones_like(frames));
  auto vote = counts.argmax(1);
  return {vote.data_ptr<int64_t>(), vote.data_ptr<int64_t>() + vote.numel()};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  Options o = parse(argc, argv);
  if (o.threads > 0) {
    torch::set_num_threads(o.threads);
    torch::set_num_interop_threads(1);
  }
  if (o.device == "cuda" && !torch::cuda::is_available()) {
    std::cerr << "error: --device cuda, but libtorch sees no CUDA device\n";
    return 2;
  }
#ifndef SEER_WITH_CUDA
  if (o.cuda_graph) {
    std::cerr << "error: --cuda-graph needs a build against a CUDA libtorch\n";
    return 2;
  }
#endif
  torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);

  torch::jit::ExtraFilesMap extra{{"meta.json", ""}};
  torch::jit::Module model;
  try {
    model = torch::jit::load(o.model, device, extra);
  } catch (const c10::Error& e) {
    std::cerr << "error: " << o.model << ": not a TorchScript archive\n";
    return 2;
  }
  if (extra["meta.json"].empty()) {
    std::cerr << "error: " << o.model << ": no meta.json inside: not a seer model\n";
    return 2;
  }
  model.eval();
  const auto features = json_string_array(extra["meta.json"], "features");
  const auto classes = json_string_array(extra["meta.json"], "classes");

  torch::Tensor x;
  if (!o.input.empty()) {
    try {
      x = torch::pickle_load(read_bytes(o.input)).toTensor().to(torch::kFloat32).contiguous();
    } catch (const std::exception& e) {
      std::cerr << "error: " << o.input << ": not a tensor written by torch.save (" << e.what()
                << ")\n";
      return 2;
    }
  } else {
    x = torch::randn({o.batch, o.time, static_cast<int64_t>(features.size())});
  }
  if (x.dim() != 3 || x.size(2) != static_cast<int64_t>(features.size())) {
    std::cerr << "error: input has shape " << x.sizes() << "; expected (batch, time, "
              << features.size() << " features)\n";
    return 2;
  }
  if (o.device == "cuda") x = x.pin_memory();

  torch::InferenceMode guard;
  auto run = [&]() {
    auto y = model.forward({x.to(device, /*non_blocking=*/true)}).toTensor();
    return y.to(torch::kCPU);
  };
  std::function<torch::Tensor()> call = run;
#ifdef SEER_WITH_CUDA
  std::optional<at::cuda::CUDAGraph> graph;
  torch::Tensor static_in, static_out, host_out;
  if (o.cuda_graph) {
    static_in = x.to(device);
    auto side = c10::cuda::getStreamFromPool();
    {
      c10::cuda::CUDAStreamGuard stream_guard(side);
      for (int i = 0; i < 3; ++i) model.forward({static_in});
      side.synchronize();
      graph.emplace();
      graph->capture_begin();
      static_out = model.forward({static_in}).toTensor();
      graph->capture_end();
    }
    host_out = torch::empty_like(static_out, torch::TensorOptions().device(torch::kCPU)).pin_memory();
    call = [&]() {
      static_in.copy_(x, /*non_blocking=*/true);
      graph->replay();
      host_out.copy_(static_out, /*non_blocking=*/true);
      torch::cuda::synchronize();
      return host_out;
    };
  }
#endif

  torch::Tensor logits;
  try {
    logits = call();
  } catch (const c10::Error& e) {
    std::cerr << "error: the model refused the input: " << e.what_without_backtrace() << "\n";
    return 2;
  }

  if (o.repeat > 0) {
    for (int i = 0; i < std::min(o.repeat, 20); ++i) call();  // warm-up
    std::vector<double> us;
    us.reserve(o.repeat);
    for (int i = 0; i < o.repeat; ++i) {
      auto t0 = std::chrono::steady_clock::now();
      call();
      auto t1 = std::chrono::steady_clock::now();
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    double mean = std::accumulate(us.begin(), us.end(), 0.0) / us.size();
    std::cout << "latency_us median " << median(us) << " mean " << mean << " batch " << x.size(0)
              << " time " << x.size(1) << " device " << o.device
              << (o.cuda_graph ? " cuda_graph" : "") << "\n";
    return 0;
  }

  if (!o.out.empty()) {
    auto bytes = torch::pickle_save(logits);
    std::ofstream f(o.out, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f) {
      std::cerr << "error: " << o.out << ": cannot write\n";
      return 2;
    }
  }
  auto frames = logits.argmax(-1).contiguous();
  auto votes = majority_vote(frames, logits.size(2));
  auto name = [&](int64_t k) {
    return k < static_cast<int64_t>(classes.size()) ? classes[k] : std::to_string(k);
  };
  for (int64_t b = 0; b < frames.size(0); ++b) {
    std::cout << b << " " << name(votes[b]) << " :";
    for (int64_t t = 0; t < frames.size(1); ++t) std::cout << " " << name(frames[b][t].item<int64_t>());
    std::cout << "\n";
  }
  return 0;
}
