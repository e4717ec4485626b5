// The session layer on a fake clock: rate limits, coalescing, ownership, deadlines, roles.
#include <gtest/gtest.h>
#include <splatcast/core/text.h>
#include <splatcast/rooms/room_model.h>

#include <algorithm>
#include <limits>

namespace splatcast::rooms {
namespace {

constexpr int64_t kSecond = 1'000'000;

// Records what the model asked for.
struct Recorder : RoomEvents {
  struct State {
    SessionId to;
    RoomSnapshot snap;
    uint32_t request_id;
  };
  struct Err {
    SessionId to;
    Refusal code;
    std::string message;
  };
  std::vector<State> states;
  std::vector<Err> errors;
  std::vector<std::pair<SessionId, uint16_t>> closes;
  std::vector<std::pair<SessionId, uint32_t>> subscribed;
  std::vector<std::pair<SessionId, uint32_t>> unsubscribed;
  std::vector<std::string> manual_ended;

  void SendRoomState(std::span<const SessionId> to, const RoomSnapshot& s, uint32_t rid) override {
    for (SessionId id : to) states.push_back({id, s, rid});
  }
  void SendError(SessionId to, uint32_t, Refusal code, const std::string& message) override {
    errors.push_back({to, code, message});
  }
  void CloseSession(SessionId id, uint16_t code, const std::string&) override {
    closes.emplace_back(id, code);
  }
  void Subscribed(SessionId id, uint32_t stream, uint32_t, int) override {
    subscribed.emplace_back(id, stream);
  }
  void Unsubscribed(SessionId id, uint32_t stream, int) override {
    unsubscribed.emplace_back(id, stream);
  }
  void ManualControlEnded(const std::string& avatar) override { manual_ended.push_back(avatar); }

  size_t StatesTo(SessionId id) const {
    return size_t(
        std::count_if(states.begin(), states.end(), [&](const State& s) { return s.to == id; }));
  }
  size_t ErrorsTo(SessionId id, Refusal code) const {
    return size_t(std::count_if(errors.begin(), errors.end(),
                                [&](const Err& e) { return e.to == id && e.code == code; }));
  }
  bool Closed(SessionId id) const {
    return std::any_of(closes.begin(), closes.end(), [&](auto& c) { return c.first == id; });
  }
};

std::vector<RoomDef> TwoRooms() {
  return {RoomDef{"main",
                  {AvatarDef{"a", "A", {{1, Codec::kH264}, {2, Codec::kJpeg}}},
                   AvatarDef{"b", "B", {{3, Codec::kH264}}}}},
          RoomDef{"locked", {AvatarDef{"c", "C", {{4, Codec::kH264}}}}}};
}

class RoomModelTest : public ::testing::Test {
 protected:
  RoomModelTest() : model_(Limits{}, TwoRooms(), &ev_) {
    Secrets s;
    s.room_tokens["locked"] = "a-long-room-token";
    model_.ApplySecrets(s, now_);
  }
  SessionId Joined(SessionId id, const std::string& name = "", const std::string& admin = "") {
    model_.Open(id, "127.0.0.1:1", now_);
    JoinRequest j;
    j.room = "main";
    j.name = name;
    j.admin_token = admin;
    model_.Join(id, j, 7, now_);
    return id;
  }
  Recorder ev_;
  RoomModel model_;
  int64_t now_ = 1000 * kSecond;
};

TEST_F(RoomModelTest, JoinAnswersTheJoinerAndTellsTheOthers) {
  Joined(1, "alice");
  ASSERT_EQ(ev_.StatesTo(1), 1u);
  EXPECT_EQ(ev_.states[0].request_id, 7u);
  EXPECT_EQ(ev_.states[0].snap.event, RoomEvent::kSnapshot);
  ASSERT_EQ(ev_.states[0].snap.viewers.size(), 1u);
  now_ += kSecond;
  Joined(2, "bob");
  ASSERT_EQ(ev_.StatesTo(1), 2u);
  auto told = std::find_if(ev_.states.begin(), ev_.states.end(), [](auto& s) {
    return s.to == 1 && s.snap.event == RoomEvent::kViewerJoined;
  });
  ASSERT_NE(told, ev_.states.end());
  EXPECT_EQ(told->snap.viewer.name, "bob");
}

TEST_F(RoomModelTest, AStateFloodIsDroppedToldOnceASecondThenClosed) {
  Joined(1);
  int admitted = 0;
  // 1000 camera changes a second; the session is closed within a second.
  for (int i = 0; i < 1000 && !ev_.Closed(1); ++i) {
    now_ += 1000;
    admitted += model_.Admit(1, MessageKind::kState, 0, now_);
  }
  EXPECT_TRUE(ev_.Closed(1));
  EXPECT_EQ(ev_.closes[0].second, 1008);
  EXPECT_LE(admitted, 120 + 60);  // the burst plus the rate over the flood's length
  EXPECT_GE(admitted, 120);
  EXPECT_LE(ev_.ErrorsTo(1, Refusal::kRateLimited), 2u);  // once a second, then the closing notice
  EXPECT_GT(model_.Counters().rate_limited[int(MessageKind::kState)], 400u);
  EXPECT_EQ(model_.Counters().closed_rate_limit, 1u);
  EXPECT_FALSE(model_.Admit(1, MessageKind::kPing, 0, now_ + kSecond))
      << "a closing session gets nothing through";
}

TEST_F(RoomModelTest, AChattyClientWithinItsLimitsIsNeverClosed) {
  Joined(1);
  // A page replaying a recording: 60 manual frames a second for a minute, plus pings and camera.
  for (int i = 0; i < 60 * 60; ++i) {
    now_ += kSecond / 60;
    EXPECT_TRUE(model_.Admit(1, MessageKind::kManual, 0, now_)) << i;
    if (i % 60 == 0) {
      EXPECT_TRUE(model_.Admit(1, MessageKind::kPing, 0, now_));
    }
    if (i % 3 == 0) {
      EXPECT_TRUE(model_.Admit(1, MessageKind::kState, 0, now_));
    }
  }
  EXPECT_FALSE(ev_.Closed(1));
  EXPECT_EQ(ev_.ErrorsTo(1, Refusal::kRateLimited), 0u);
}

TEST_F(RoomModelTest, SlightlyTooFastIsDroppedButNotClosed) {
  Joined(1);
  // 120 camera changes a second (a 120 Hz mouse without throttling): half dropped, never closed.
  int admitted = 0;
  for (int i = 0; i < 120 * 30; ++i) {
    now_ += kSecond / 120;
    admitted += model_.Admit(1, MessageKind::kState, 0, now_);
  }
  EXPECT_FALSE(ev_.Closed(1));
  EXPECT_NEAR(admitted, 60 * 30 + 120, 5);
}

TEST_F(RoomModelTest, RoomStateIsCoalescedToTenASecondAndEndsOnTheLatestCamera) {
  Joined(1);
  for (SessionId v = 2; v <= 5; ++v) Joined(v);
  now_ += kSecond;
  model_.Tick(now_);
  const size_t before = ev_.StatesTo(2);
  for (int i = 0; i < 1000;
       ++i) {  // a second of camera changes (admitted, so the coalescing alone)
    now_ += 1000;
    model_.SetCamera(1, "a", Camera{float(i % 360), 0, 1.5f, 0}, 0, now_);
    model_.Tick(now_);
  }
  now_ += kSecond;
  model_.Tick(now_);
  const size_t got = ev_.StatesTo(2) - before;
  EXPECT_GE(got, 9u);
  EXPECT_LE(got, 12u);
  const auto& last = ev_.states.back().snap;
  EXPECT_FLOAT_EQ(last.avatars[0].camera.yaw_deg, 999 % 360);
  EXPECT_EQ(last.event, RoomEvent::kChanged);
}

TEST_F(RoomModelTest, AnIsolatedChangeGoesOutAtOnce) {
  Joined(1);
  Joined(2);
  now_ += kSecond;
  model_.Tick(now_);  // bob's join, coalesced behind alice's
  now_ += kSecond;
  const size_t before = ev_.StatesTo(2);
  model_.SetCamera(1, "a", Camera{10, 0, 1.5f, 0}, 0, now_);
  EXPECT_EQ(ev_.StatesTo(2), before + 1);
  EXPECT_EQ(ev_.states.back().snap.event, RoomEvent::kAvatarChanged);
  model_.SetCamera(1, "a", Camera{10, 0, 1.5f, 0}, 0, now_ + kSecond);  // no change: nothing sent
  EXPECT_EQ(ev_.StatesTo(2), before + 1);
}

TEST_F(RoomModelTest, CameraOutOfRangeIsRefused) {
  Joined(1);
  EXPECT_FALSE(model_.SetCamera(1, "a", Camera{0, 95, 1, 0}, 3, now_));
  EXPECT_FALSE(
      model_.SetCamera(1, "a", Camera{0, 0, std::numeric_limits<float>::quiet_NaN(), 0}, 3, now_));
  EXPECT_FALSE(model_.SetCamera(1, "c", Camera{}, 3, now_)) << "c is in another room";
  EXPECT_EQ(ev_.ErrorsTo(1, Refusal::kInvalidArgument), 2u);
  EXPECT_EQ(ev_.ErrorsTo(1, Refusal::kUnknownAvatar), 1u);
}

TEST_F(RoomModelTest, UnjoinedSessionsAreClosedAtTheJoinDeadline) {
  model_.Open(1, "p", now_);
  Joined(2);
  model_.Tick(now_ + 9 * kSecond);
  EXPECT_TRUE(ev_.closes.empty());
  model_.Tick(now_ + 10 * kSecond);
  ASSERT_EQ(ev_.closes.size(), 1u);
  EXPECT_EQ(ev_.closes[0], std::make_pair(SessionId(1), uint16_t(1008)));
  // Leaving a room starts the deadline again.
  model_.Leave(2, now_ + 20 * kSecond);
  model_.Tick(now_ + 29 * kSecond);
  EXPECT_FALSE(ev_.Closed(2));
  model_.Tick(now_ + 30 * kSecond);
  EXPECT_TRUE(ev_.Closed(2));
  EXPECT_EQ(model_.Counters().closed_join_timeout, 2u);
}

TEST_F(RoomModelTest, NamesAreValidUtf8CutOnACharacterBoundary) {
  Joined(1, std::string(63, 'x') + "\xE2\x82\xAC");  // 63 ASCII + the euro sign = 66 bytes
  Joined(2, "line\nbreak\x7F");
  Joined(3, "   ");
  auto snap = model_.Snapshot("main");
  ASSERT_EQ(snap.viewers.size(), 3u);
  EXPECT_EQ(snap.viewers[0].name, std::string(63, 'x'));
  EXPECT_EQ(snap.viewers[1].name, "line break ");
  EXPECT_EQ(snap.viewers[2].name, "viewer-3");
  for (const auto& v : snap.viewers) EXPECT_TRUE(core::IsValidUtf8(v.name));
}

TEST_F(RoomModelTest, EchoedIdsInErrorsStayValidUtf8) {
  Joined(1);
  std::string id = std::string(63, 'y') + "\xE2\x82\xAC";
  EXPECT_FALSE(model_.AvatarInRoom(1, id, 0, "start_replay"));
  ASSERT_FALSE(ev_.errors.empty());
  EXPECT_TRUE(core::IsValidUtf8(ev_.errors.back().message)) << ev_.errors.back().message;
}

TEST_F(RoomModelTest, ManualControlBelongsToItsHolderUntilItLeaves) {
  Secrets s;
  s.admin_token = "the-admin-token-0123";
  model_.ApplySecrets(s, now_);
  Joined(1, "alice", "the-admin-token-0123");
  Joined(2, "bob", "the-admin-token-0123");
  Joined(3, "carol");
  EXPECT_TRUE(model_.RequireControl(1, 0, "set_blendshapes"));
  EXPECT_FALSE(model_.RequireControl(3, 0, "set_blendshapes"));
  EXPECT_TRUE(model_.TakeManual(1, "a", 0, now_));
  EXPECT_TRUE(model_.TakeManual(1, "a", 0, now_)) << "its own";
  auto snap = model_.Snapshot("main");
  EXPECT_EQ(snap.avatars[0].manual_holder.id, 1u);
  EXPECT_EQ(snap.avatars[0].manual_holder.name, "alice");
  EXPECT_EQ(snap.avatars[1].manual_holder.id, 0u);
  // An admin takes it over; the holder leaving then ends nothing of bob's.
  EXPECT_TRUE(model_.TakeManual(2, "a", 0, now_));
  EXPECT_EQ(model_.Snapshot("main").avatars[0].manual_holder.name, "bob");
  model_.Close(1, now_);
  EXPECT_TRUE(ev_.manual_ended.empty());
  model_.Close(2, now_);
  ASSERT_EQ(ev_.manual_ended, std::vector<std::string>{"a"});
  EXPECT_EQ(model_.Snapshot("main").avatars[0].manual_holder.id, 0u);
}

TEST_F(RoomModelTest, WithoutAnAdminTokenTheHolderIsRespected) {
  Joined(1, "alice");
  Joined(2, "bob");
  EXPECT_TRUE(model_.TakeManual(1, "a", 0, now_));
  EXPECT_FALSE(model_.TakeManual(2, "a", 0, now_));
  EXPECT_EQ(ev_.ErrorsTo(2, Refusal::kPermissionDenied), 1u);
  EXPECT_NE(ev_.errors.back().message.find("alice"), std::string::npos);
  EXPECT_FALSE(model_.ReleaseManual(2, "a", 0, now_));
  EXPECT_TRUE(model_.ReleaseManual(1, "a", 0, now_));
  EXPECT_TRUE(model_.TakeManual(2, "a", 0, now_));
}

TEST_F(RoomModelTest, AdminRightsEndWhenTheAdminTokenChanges) {
  Secrets s;
  s.admin_token = "old-admin-token-0123";
  model_.ApplySecrets(s, now_);
  Joined(1, "admin", "old-admin-token-0123");
  ASSERT_TRUE(model_.TakeManual(1, "a", 0, now_));
  s.admin_token = "new-admin-token-4567";
  model_.ApplySecrets(s, now_);
  EXPECT_FALSE(model_.RequireControl(1, 0, "start_recording"));
  EXPECT_EQ(ev_.manual_ended, std::vector<std::string>{"a"});
  EXPECT_EQ(model_.Counters().admin_revoked, 1u);
  // Rejoining with the new token gives them back.
  JoinRequest j{"main", "", "new-admin-token-4567", "admin", std::nullopt};
  model_.Join(1, j, 0, now_);
  EXPECT_TRUE(model_.RequireControl(1, 0, "start_recording"));
}

TEST_F(RoomModelTest, TokensOpenRoomsAndGuessersAreClosed) {
  model_.Open(1, "p", now_);
  JoinRequest j{"locked", "a-long-room-token", "", "x", std::nullopt};
  model_.Join(1, j, 0, now_);
  EXPECT_EQ(model_.ViewersPerRoom().at("locked"), 1u);
  model_.Open(2, "p", now_);
  for (int i = 0; i < 6; ++i) {
    j.token = "guess" + std::to_string(i);
    model_.Join(2, j, 0, now_);
  }
  EXPECT_EQ(ev_.ErrorsTo(2, Refusal::kPermissionDenied), 6u);
  EXPECT_TRUE(ev_.Closed(2));
  EXPECT_EQ(model_.Counters().refusals.at("bad_token"), 6u);
  for (const auto& e : ev_.errors)
    EXPECT_EQ(e.message.find("guess"), std::string::npos) << "never echo a token";
}

TEST_F(RoomModelTest, SubscriptionsFollowJoinsAndLeaves) {
  model_.Open(1, "p", now_);
  model_.Subscribe(1, 1, 0);
  EXPECT_EQ(ev_.ErrorsTo(1, Refusal::kNotInRoom), 1u);
  JoinRequest j{"main", "", "", "x", Codec::kH264};
  model_.Join(1, j, 0, now_);
  EXPECT_EQ(ev_.subscribed.size(), 2u);  // streams 1 and 3
  EXPECT_EQ(model_.Subscribers(1), std::vector<SessionId>{1});
  model_.Subscribe(1, 4, 0);  // another room's stream
  EXPECT_EQ(ev_.ErrorsTo(1, Refusal::kUnknownStream), 1u);
  model_.Subscribe(1, 2, 0);
  EXPECT_TRUE(model_.IsSubscribed(1, 2));
  model_.Leave(1, now_);
  EXPECT_EQ(ev_.unsubscribed.size(), 3u);
  EXPECT_TRUE(model_.Subscribers(1).empty());
}

TEST_F(RoomModelTest, TooManyRefusalsClose) {
  Joined(1);
  for (int i = 0; i < 21; ++i) model_.Refuse(1, 0, Refusal::kBadMessage, "bad", "parse");
  EXPECT_TRUE(ev_.Closed(1));
  EXPECT_EQ(model_.Counters().refusals.at("parse"), 21u);
}

TEST_F(RoomModelTest, ReportedRoundTripIsKeptPerSessionAndNonsenseIgnored) {
  Joined(1);
  auto rtt = [&] {
    for (const auto& s : model_.JoinedSessions()) {
      if (s.id == 1) return s.rtt_us;
    }
    return int64_t{-1};
  };
  EXPECT_EQ(rtt(), 0) << "nothing reported yet";
  model_.ReportRtt(1, 2345);
  EXPECT_EQ(rtt(), 2345);
  model_.ReportRtt(1, -5);
  model_.ReportRtt(1, kMaxReportedRttUs + 1);
  EXPECT_EQ(rtt(), 2345) << "a negative or absurd report keeps the last good one";
  model_.ReportRtt(99, 10);  // an unknown session is ignored
}

TEST_F(RoomModelTest, VoiceGoesToTheOthersInTheRoom) {
  model_.Open(9, "p", now_);
  EXPECT_FALSE(model_.AudioTargets(9, "", 60, 0, now_)) << "not joined";
  EXPECT_EQ(ev_.ErrorsTo(9, Refusal::kNotInRoom), 1u);
  Joined(1, "alice");
  Joined(2, "bob");
  Joined(3, "carol");
  auto to = model_.AudioTargets(1, "a", 60, 0, now_);
  ASSERT_TRUE(to);
  EXPECT_EQ(*to, (std::vector<SessionId>{2, 3}));
  EXPECT_FALSE(model_.AudioTargets(1, "a", 2000, 0, now_)) << "larger than any Opus packet";
  EXPECT_FALSE(model_.AudioTargets(1, "c", 60, 0, now_)) << "an avatar of another room";
  EXPECT_EQ(model_.Counters().audio_forwarded, 1u);
}

TEST_F(RoomModelTest, AMutedSpeakerIsDroppedToldOnceASecondAndNotClosed) {
  Secrets s;
  s.admin_token = "the-admin-token-0123";
  model_.ApplySecrets(s, now_);
  Joined(1, "admin", "the-admin-token-0123");
  Joined(2, "loud");
  EXPECT_FALSE(model_.Mute(2, 1, true, 0, now_)) << "only an admin mutes";
  ASSERT_TRUE(model_.Mute(1, 2, true, 0, now_));
  EXPECT_TRUE(model_.Snapshot("main").viewers[1].muted);
  const size_t before = ev_.ErrorsTo(2, Refusal::kPermissionDenied);
  for (int i = 0; i < 100; ++i) {  // two seconds of a client that has not noticed
    now_ += 20'000;
    EXPECT_FALSE(model_.AudioTargets(2, "", 60, 0, now_));
  }
  EXPECT_EQ(ev_.ErrorsTo(2, Refusal::kPermissionDenied) - before, 2u);
  EXPECT_FALSE(ev_.Closed(2));
  ASSERT_TRUE(model_.Mute(1, 2, false, 0, now_));
  EXPECT_TRUE(model_.AudioTargets(2, "", 60, 0, now_));
}

TEST(RoomModelVoice, ARoomWithoutVoiceForwardsNothing) {
  Recorder ev;
  RoomDef quiet{"quiet", {AvatarDef{"q", "Q", {{1, Codec::kH264}}, {}}}, false};
  RoomModel model(Limits{}, {quiet}, &ev);
  for (SessionId id : {1, 2}) {
    model.Open(id, "p", 0);
    model.Join(id, JoinRequest{"quiet", "", "", "x", std::nullopt}, 0, 0);
  }
  EXPECT_FALSE(model.AudioTargets(1, "", 60, 0, 0));
  EXPECT_EQ(ev.ErrorsTo(1, Refusal::kPermissionDenied), 1u);
  EXPECT_EQ(model.Counters().audio_refused, 1u);
}

}  // namespace
}  // namespace splatcast::rooms
