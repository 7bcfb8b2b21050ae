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
// A model whose weights differ from meta.json's weights_sha256 (a damaged file) is
// refused with exit status 2, as seer.infer refuses it.
#include <torch/script.h>
#include <torch/torch.h>

#ifdef SEER_WITH_CUDA
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#endif

#include <algorithm>
#include <array>
#include <cstdint>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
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

// SHA-256 (FIPS 180-4), enough of it to check meta.json's weights_sha256 without a crypto
// library beside libtorch.
class Sha256 {
 public:
  void update(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    total_ += size;
    while (size > 0) {
      size_t take = std::min(size, size_t{64} - used_);
      std::copy(p, p + take, block_.begin() + used_);
      used_ += take, p += take, size -= take;
      if (used_ == 64) compress(), used_ = 0;
    }
  }
  void update(const std::string& s) { update(s.data(), s.size()); }

  std::string hex() {
    uint64_t bits = total_ * 8;
    const uint8_t one = 0x80, zero = 0;
    update(&one, 1);
    while (used_ != 56) update(&zero, 1);
    uint8_t length[8];
    for (int i = 0; i < 8; ++i) length[i] = static_cast<uint8_t>(bits >> (56 - 8 * i));
    update(length, 8);
    static const char* digits = "0123456789abcdef";
    std::string out;
    for (uint32_t word : h_)
      for (int shift = 28; shift >= 0; shift -= 4) out += digits[(word >> shift) & 0xf];
    return out;
  }

 private:
  static uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

  void compress() {
    static const uint32_t k[64] = {
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2};
    uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = uint32_t{block_[4 * i]} << 24 | uint32_t{block_[4 * i + 1]} << 16 |
             uint32_t{block_[4 * i + 2]} << 8 | uint32_t{block_[4 * i + 3]};
    for (int i = 16; i < 64; ++i) {
      uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3], e = h_[4], f = h_[5], g = h_[6],
             h = h_[7];
    for (int i = 0; i < 64; ++i) {
      uint32_t t1 = h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + k[i] + w[i];
      uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
      h = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
    }
    uint32_t add[8] = {a, b, c, d, e, f, g, h};
    for (int i = 0; i < 8; ++i) h_[i] += add[i];
  }

  std::array<uint8_t, 64> block_{};
  size_t used_ = 0;
  uint64_t total_ = 0;
  uint32_t h_[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
};

// Python's str(dtype) without "torch.", for the dtypes a model holds.
std::string dtype_name(c10::ScalarType type) {
  switch (type) {
    case c10::kFloat: return "float32";
    case c10::kDouble: return "float64";
    case c10::kHalf: return "float16";
    case c10::kBFloat16: return "bfloat16";
    case c10::kLong: return "int64";
    case c10::kInt: return "int32";
    case c10::kShort: return "int16";
    case c10::kChar: return "int8";
    case c10::kByte: return "uint8";
    case c10::kBool: return "bool";
    default: return c10::toString(type);
  }
}

// seer.contract.weights_digest in C++: SHA-256 over each tensor of the state (parameters
// and buffers) in name order, "name:torch.dtype:(shape);" and then its bytes.
std::string weights_digest(const torch::jit::Module& model) {
  std::map<std::string, torch::Tensor> state;
  for (const auto& p : model.named_parameters(/*recurse=*/true)) state[p.name] = p.value;
  for (const auto& b : model.named_buffers(/*recurse=*/true)) state[b.name] = b.value;
  Sha256 digest;
  for (const auto& [name, value] : state) {
    auto tensor = value.detach().to(torch::kCPU).contiguous();
    std::string shape = "(";
    for (int64_t i = 0; i < tensor.dim(); ++i)
      shape += (i ? ", " : "") + std::to_string(tensor.size(i));
    shape += tensor.dim() == 1 ? ",)" : ")";
    digest.update(name + ":torch." + dtype_name(tensor.scalar_type()) + ":" + shape + ";");
    digest.update(tensor.data_ptr(), tensor.numel() * tensor.element_size());
  }
  return digest.hex();
}

// The string value of meta.json's `key` ("" where it has none).
std::string json_string(const std::string& json, const std::string& key) {
  auto at = json.find("\"" + key + "\"");
  if (at == std::string::npos) return "";
  auto open = json.find('"', json.find(':', at) + 1);
  auto close = json.find('"', open + 1);
  return open == std::string::npos || close == std::string::npos
             ? ""
             : json.substr(open + 1, close - open - 1);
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
  // A damaged archive is refused, as seer.infer.load_model refuses it, rather than
  // predicting something else without a word (models exported before the digest have none).
  const auto expected = json_string(extra["meta.json"], "weights_sha256");
  if (!expected.empty() && weights_digest(model) != expected) {
    std::cerr << "error: " << o.model
              << ": the weights differ from meta.json's weights_sha256: the file is damaged\n";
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
