#include "rig/pair_folds.h"

#include <algorithm>
#include <cctype>
#include <map>

namespace facerig {

namespace {

bool IsSideToken(const std::string& t) {
  std::string l;
  for (char c : t) l += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return l == "l" || l == "r" || l == "left" || l == "right";
}

}  // namespace

std::string SideFreeName(const std::string& name) {
  // Words: split at separators and before an upper-case letter that follows a lower-case one.
  std::vector<std::string> words, seps;
  std::string cur, sep;
  auto flush = [&] {
    words.push_back(cur);
    seps.push_back(sep);
    cur.clear();
    sep.clear();
  };
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (c == '_' || c == '-' || c == '.' || c == ' ') {
      flush();
      sep = std::string(1, c);
      continue;
    }
    if (std::isupper(static_cast<unsigned char>(c)) && !cur.empty() &&
        std::islower(static_cast<unsigned char>(cur.back())))
      flush();
    cur += c;
  }
  flush();
  std::string out;
  for (size_t i = 0; i < words.size(); ++i) {
    out += seps[i];
    if (IsSideToken(words[i])) {
      out += '*';
    } else {
      for (char c : words[i]) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  return out;
}

namespace {

// Whether every name is one prefix followed by digits (f0000, f0001, ...: frames of a take).
bool NumberedFrames(const std::vector<std::string>& names) {
  std::string prefix;
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i];
    size_t end = n.size();
    while (end > 0 && std::isdigit(static_cast<unsigned char>(n[end - 1]))) --end;
    if (end == n.size()) return false;
    if (i == 0) prefix = n.substr(0, end);
    else if (n.substr(0, end) != prefix) return false;
  }
  return !names.empty();
}

}  // namespace

std::vector<int> PairedFolds(const std::vector<std::string>& names, int folds, int* used) {
  const int n = static_cast<int>(names.size());
  if (NumberedFrames(names)) {
    // Neighbouring frames are near copies: contiguous runs, so a held-out frame's neighbours
    // are held out with it.
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return names[a].size() != names[b].size() ? names[a].size() < names[b].size()
                                                : names[a] < names[b];
    });
    const int k = std::max(1, std::min(folds, n));
    std::vector<int> fold(n);
    for (int r = 0; r < n; ++r)
      fold[order[r]] = static_cast<int>(static_cast<long long>(r) * k / n);
    if (used) *used = k;
    return fold;
  }
  std::map<std::string, std::vector<int>> groups;
  for (int i = 0; i < n; ++i) groups[SideFreeName(names[i])].push_back(i);
  std::vector<std::vector<int>> order;
  if (groups.size() < 2) {
    for (int i = 0; i < n; ++i) order.push_back({i});
  } else {
    for (auto& [key, members] : groups) order.push_back(members);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  const int k = std::max(1, std::min<int>(folds, static_cast<int>(order.size())));
  std::vector<int> fold(n, 0), load(k, 0);
  for (const auto& g : order) {
    const int f = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    for (int i : g) fold[i] = f;
    load[f] += static_cast<int>(g.size());
  }
  if (used) *used = k;
  return fold;
}

}  // namespace facerig
