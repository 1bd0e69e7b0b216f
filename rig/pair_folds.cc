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

std::vector<int> PairedFolds(const std::vector<std::string>& names, int folds, int* used) {
  const int n = static_cast<int>(names.size());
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
