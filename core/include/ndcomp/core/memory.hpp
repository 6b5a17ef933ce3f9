#pragma once
/// Large flat arrays: reserve them with transparent huge pages advised, because on the virtual
/// machines ndcomp runs on a 4 KiB page fault costs microseconds (measured: a 1M-block program's
/// check spends a third of its time faulting pages in without this).

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>

namespace ndcomp {

/// Advises huge pages for the whole 2 MiB pages inside [data, data + bytes). Harmless where
/// transparent huge pages are off; must run before the memory is first touched to matter.
inline void advise_huge_pages(const void* data, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 2 * kHuge) return;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

/// v.reserve(n), with huge pages advised for the new storage.
template <typename Vector>
void reserve_huge(Vector& v, std::size_t n) {
  v.reserve(n);
  advise_huge_pages(v.data(), v.capacity() * sizeof(*v.data()));
}

}  // namespace ndcomp
