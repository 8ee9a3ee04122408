// Binary checkpoints, written atomically (a temporary file, flushed, then renamed over the old
// one), so a run that dies loses at most the work since the last checkpoint and never leaves a
// half-written checkpoint behind.
//
// Layout (native endianness, doubles as IEEE 754): "SJCK", version, then length-prefixed blocks.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <shearjam/core/neighbour_list.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace shearjam {

/// Version 3: ProtocolProgress gained loaded_strain (steady preparation). Version 4: the
/// stepper memory (SteppingMemory: reals, integers) after the neighbour list. Version 5:
/// ProtocolProgress gained steer_near (a continued preparation takes the same intervals).
/// Version 6: the neighbour list's reference orientations (Snapshot::ref_theta) after ref_y.
/// Version 5 is still read (without them: a list of oriented particles is then rebuilt at the
/// first step, so such a resume does not repeat the original run's bits).
inline constexpr char checkpoint_format_version = 6;
inline constexpr char oldest_checkpoint_format_version = 5;

class CheckpointWriter {
 public:
  template <class T>
  requires std::is_trivially_copyable_v<T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  template <class T>
  void put_vector(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    for (const T& x : v) put(x);
  }
  void put_neighbours(const NeighbourList::Snapshot& s) {
    put_vector(s.pairs);
    put_vector(s.ref_x);
    put_vector(s.ref_y);
    put_vector(s.ref_theta);
    put(s.skin);
    put(s.builds);
  }
  /// Write to path atomically.
  void commit(const std::filesystem::path& path) const {
    const auto tmp = path.string() + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      const char magic[8] = {'S', 'J', 'C', 'K', 0, 0, 0, checkpoint_format_version};
      out.write(magic, 8);
      out.write(bytes_.data(), static_cast<std::streamsize>(bytes_.size()));
      out.flush();
      if (!out) throw std::runtime_error("cannot write checkpoint " + tmp);
    }
    std::filesystem::rename(tmp, path);
  }

 private:
  std::vector<char> bytes_;
};

class CheckpointReader {
 public:
  explicit CheckpointReader(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read checkpoint " + path.string());
    bytes_.assign(std::istreambuf_iterator<char>(in), {});
    if (bytes_.size() < 8 || bytes_[0] != 'S' || bytes_[1] != 'J' || bytes_[2] != 'C' ||
        bytes_[3] != 'K' || bytes_[7] > checkpoint_format_version ||
        bytes_[7] < oldest_checkpoint_format_version)
      throw std::runtime_error("not a shearjam checkpoint (or another version): " + path.string());
    version_ = bytes_[7];
    pos_ = 8;
  }
  template <class T>
  requires std::is_trivially_copyable_v<T> T get() {
    if (pos_ + sizeof(T) > bytes_.size()) throw std::runtime_error("truncated checkpoint");
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <class T>
  std::vector<T> get_vector() {
    const auto n = get<std::uint64_t>();
    if (n > bytes_.size()) throw std::runtime_error("corrupt checkpoint");
    std::vector<T> v(n);
    for (auto& x : v) x = get<T>();
    return v;
  }
  NeighbourList::Snapshot get_neighbours() {
    NeighbourList::Snapshot s;
    s.pairs = get_vector<NeighbourPair>();
    s.ref_x = get_vector<double>();
    s.ref_y = get_vector<double>();
    if (version_ >= 6) s.ref_theta = get_vector<double>();
    s.skin = get<double>();
    s.builds = get<long>();
    return s;
  }

 private:
  std::vector<char> bytes_;
  std::size_t pos_ = 0;
  char version_ = checkpoint_format_version;
};

}  // namespace shearjam
