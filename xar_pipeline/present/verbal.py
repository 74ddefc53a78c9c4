"""Verbal explanations: the sentences a robot says.

Each section below is one family of explanations; every function takes plain values (names,
cells, numbers) and returns a sentence, so the wording lives in one place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

from xar_pipeline.envs.grid import DIRECTION_NAMES, Cell, ahead_of, cell_at_offset
from xar_pipeline.envs.keydoor import KeyDoorLayout, cell_at
from xar_pipeline.envs.minigrid_world import restore
from xar_pipeline.present.conditions import (
    ACTED_ON,
    NO_DIFFERENCE,
    NO_IMPORTANT_SCENE,
    NO_USER_MODEL,
    Choice,
)
from xar_pipeline.types import Scene
from xar_pipeline.views.egocentric import label

# -- the key/door study (Sakai, Nagai & Abe 2023, §IV-E) ---------------------------------------


def place(cell: Cell, locations: Mapping[str, Cell]) -> str:
    """A cell by its name in the scenario ("location B"), else by its coordinates."""
    for name, named in locations.items():
        if tuple(named) == tuple(cell):
            return f"location {name}"
    return f"({cell[0]},{cell[1]})"


def scene_phrase(scene: Scene, room, locations: Mapping[str, Cell], take: str = "get") -> str:
    """What the agent does in ``scene``, as a verb phrase: "get the key at location B"."""
    t = scene.transition
    name = scene.concept.name
    if name == "take the key" or (t.action == "pickup" and t.next_state[3] > t.state[3]):
        return f"{take} the key at {place(ahead_of(t.state), locations)}"
    if name == "open the door" or (t.action == "open" and t.next_state[4] > t.state[4]):
        return f"open the door at {place(ahead_of(t.state), locations)}"
    for obj, cell in (("goal", room.goal), ("door", room.door), ("key", _key_cell(room, t))):
        if not name.endswith(f" the {obj}") or cell is None:
            continue
        if name.startswith(("move toward", "turn toward")):
            # Heading for an object is said as the intention, as the robot of Fig. 7 says
            # "I am going to get the key at location B" while it walks there.
            intention = {"key": "get the key", "goal": "reach the goal",
                         "door": "go through the door" if t.state[4] else "open the door"}
            return f"{intention[obj]} at {place(cell, locations)}"
        return f"{name} at {place(cell, locations)}"
    if scene.concept.changes:
        return name
    return plain_phrase(t)


def plain_phrase(transition) -> str:
    """A step whose concept is about nothing: "go straight south", "turn left"."""
    action = transition.action
    return ("go straight " + DIRECTION_NAMES[transition.state[2] % 4] if action == "forward"
            else "turn " + action if action in ("left", "right") else f"try to {action}")


def because(denied: Sequence[tuple[str, Cell]], revealed: Sequence[tuple[str, Cell]],
            locations: Mapping[str, Cell]) -> str:
    """Why, in the user's terms: what the user's map has that the room does not ("there is
    no key at location A now"), else what the room has that the user's map does not."""
    if denied:
        obj, cell = denied[0]
        return f"there is no {obj} at {place(cell, locations)} now"
    if revealed:
        obj, cell = revealed[0]
        return f"the {obj} is at {place(cell, locations)}"
    return ""


#: what the robot says when a condition has no scene to show, by the condition's reason
NOTHING_TO_SHOW = {
    NO_DIFFERENCE: "As far as I can tell we have the same map of this room, so I have nothing "
                   "to point out.",
    NO_IMPORTANT_SCENE: "No step of my plan from here stands out as important, so I have no "
                        "scene to point out.",
    NO_USER_MODEL: "I do not know how you picture this room, so I cannot point out where your "
                   "map differs from mine.",
}
NO_PLAN = "I have no plan from here to the goal, so I have no scene to show."


def nothing_to_show(choice: Choice, scenes: Sequence[Scene]) -> str:
    """The sentence of a condition that picked no scene: no plan at all, else why it picked
    none; a ``wmimp`` that fell back to ``imp`` says what ``imp`` says."""
    if not scenes:
        return NO_PLAN
    reason = NO_IMPORTANT_SCENE if choice.fallback else choice.reason
    return NOTHING_TO_SHOW.get(reason, "I have no scene to point out here.")


def explain_choice(choice: Choice, scenes: Sequence[Scene], room,
                   locations: Mapping[str, Cell], denied: Sequence[tuple[str, Cell]] = (),
                   revealed: Sequence[tuple[str, Cell]] = (), *, say) -> str:
    """The sentence of one condition (§IV-E's forms); ``say(scene, room, locations, take)``
    says one scene in the room's world (:func:`scene_phrase` for the key/door room,
    :func:`object_phrase` for a MiniGrid env's).

    - one scene that differs for the user (wmimp, compwm, incompwm), with the objects the
      user's map has and the room has not (``denied``) or the reverse (``revealed``): "I am
      going to get the key at location B because there is no key at location A now."
    - one scene (imp, random, a wmimp that fell back): "I am going to get the key at
      location B."
    - every scene (all): "After going straight south, I am going to pick up the key at
      location B, open the door at (3,2), and reach the goal at (5,5)."
    - no scene: why there is none (:func:`nothing_to_show`), "As far as I can tell we have
      the same map of this room, so I have nothing to point out."
    """
    by_step = {s.step: s for s in scenes}
    chosen = [by_step[step] for step in choice.steps]
    if not chosen:
        return nothing_to_show(choice, scenes)
    def phrase(scene: Scene, take: str = "get") -> str:
        return say(scene, room, locations, take)
    if choice.condition == "all":
        return sequence_sentence(chosen, phrase, locations)
    sentence = f"I am going to {phrase(chosen[0])}"
    if not denied and revealed and sentence.endswith(place(revealed[0][1], locations)):
        revealed = ()  # "get the key at B because the key is at B" says nothing more
    reason = because(denied, revealed, locations)
    return sentence + (f" because {reason}." if reason else ".")


def sequence_sentence(scenes: Sequence[Scene], say_act, locations: Mapping[str, Cell]) -> str:
    """Every step, moves in one heading merged: "After going straight south, I am going to
    pick up the key at location B, ..."; moves before the first pickup or door go first.
    ``say_act(scene, take)`` says a step that acts on a thing."""
    phrases: list[str] = []
    first_act = None
    for scene in scenes:
        t = scene.transition
        if t.action == "forward" and t.next_state[:2] != t.state[:2]:
            phrase = "go straight " + DIRECTION_NAMES[t.state[2] % 4]
            if t.terminated:  # the step onto the goal ends the episode
                phrase = f"reach the goal at {place(t.next_state[:2], locations)}"
            if not phrases or phrases[-1] != phrase:
                phrases.append(phrase)
        elif t.action in ACTED_ON and t.next_state != t.state:
            first_act = len(phrases) if first_act is None else first_act
            phrases.append(say_act(scene, take="pick up"))
    first_act = first_act or 0  # no act: every phrase is said after "I am going to"
    before, rest = phrases[:first_act], phrases[first_act:]
    intro = f"After {_join([_gerund(p) for p in before])}, I" if before else "I"
    return f"{intro} am going to {_join(rest)}."


def _gerund(phrase: str) -> str:
    verb, _, rest = phrase.partition(" ")
    return {"go": "going", "turn": "turning", "reach": "reaching"}.get(verb, verb) + " " + rest


def _join(parts: Sequence[str]) -> str:
    if len(parts) <= 2:
        return " and ".join(parts)
    return ", ".join(parts[:-1]) + ", and " + parts[-1]


#: what heading for a thing is said as, by its kind: the intention (Fig. 7's "I am going to
#: get the key at location B" while the robot walks there)
INTENTIONS = {"key": "get the {}", "ball": "get the {}", "box": "get to the {}",
              "door": "go to the {}", "goal": "reach the {}"}


def object_phrase(scene: Scene, room, locations: Mapping[str, Cell], take: str = "get") -> str:
    """A step in any MiniGrid env's room, from its concept's name and objects: "pick up the
    yellow key at (1,2)", "open the yellow door at location B", "get the yellow key at (1,2)"
    for "move toward the yellow key"; a step that acts on a thing its concept does not name
    says the thing in the cell ahead ("pick up the red ball at (3,1)")."""
    t, concept = scene.transition, scene.concept
    name = concept.name
    # the object the name is about ("step past the lava": the lava, not the goal beside it),
    # where the view placed it
    named = next((o for o in concept.objects or () if o.offset is not None
                  and name.endswith(" the " + label((o.kind, o.colour)))), None)
    where = "" if named is None else (
        f" at {place(cell_at_offset(t.state, *named.offset), locations)}")
    if name.startswith(("move toward the ", "turn toward the ")) and named is not None:
        thing = name.split(" the ", 1)[1]
        return INTENTIONS.get(named.kind, "move toward the {}").format(thing) + where
    if t.action in ACTED_ON and t.next_state != t.state and not name.startswith(
            ("pick up", "open", "unlock", "drop", "close")):
        thing = thing_ahead(room, t.state)
        verb = take if t.action == "pickup" else "open"
        return f"{verb} the {thing} at {place(ahead_of(t.state), locations)}"
    if name.startswith("pick up the ") and take != "pick up":
        name = take + name[len("pick up"):]
    if concept.changes:
        return name + where
    return plain_phrase(t)


def thing_ahead(room, state) -> str:
    """What lies in the cell the agent faces in ``state``, in MiniGrid's words: "yellow key"."""
    restore(room.env, state)
    found = room.env.unwrapped.grid.get(*ahead_of(state))
    if found is None:
        return "floor"
    return found.type if found.type in ("goal", "lava", "wall") else f"{found.color} {found.type}"


def action_words(room: KeyDoorLayout, state, action: str) -> str:
    """``action`` in ``state`` of the key/door room as a direct answer says it: "turn left",
    "go forward", "pick up the key" (the thing ahead named where the action acts on it),
    "open the door"."""
    if action in ("left", "right", "forward"):
        return move_words(action)
    ahead = cell_at(room, state, *ahead_of(state))
    if action == "pickup":
        return "pick up the key" if ahead == "key" else "pick up"
    return "open the door" if ahead in ("door", "open_door") else "open"


def move_words(action: str) -> str:
    """A move as a direct answer says it: "turn left", "go forward"."""
    return "go forward" if action == "forward" else f"turn {action}"


def object_action_words(room, state, action: str) -> str:
    """``action`` in ``state`` of any MiniGrid env's room as a direct answer says it: "pick
    up the yellow key", "open the yellow door", "drop what I carry"."""
    if action in ("left", "right", "forward"):
        return move_words(action)
    thing = thing_ahead(room, state)
    if action == "pickup":
        return f"pick up the {thing}" if thing not in ("floor", "wall", "goal", "lava") \
            else "pick up"
    if action == "toggle":
        return f"open the {thing}" if thing.endswith(("door", "box")) else "toggle"
    return {"drop": "drop what I carry", "done": "say I am done"}.get(action, action)


def _key_cell(room, transition) -> Cell | None:
    taken = transition.state[3]
    keys = [k for i, k in enumerate(room.keys) if i + 1 != taken]
    return tuple(keys[0]) if len(keys) == 1 and not taken else None


# -- probability of success (Cruz et al.) ------------------------------------------------------
# The talk's forms (Cruz, Young, Dazeley & Vamplew, IROS 2022): a "why?" question about the
# action taken and a counterfactual "why not?" question about another one, each answered
# technically (with the Q-value) or human-like (with the probability of success). Names and
# numbers in, sentence out, so that any tabular agent (the grid world, the pet robot) says them.


@dataclass(frozen=True)
class ActionWords:
    """How a sentence says an action: ``base`` "move to the east" (I did not ...),
    ``past`` "moved to the east" (I ...), ``gerund`` "moving to the east" (instead ...)."""

    base: str
    past: str
    gerund: str


def percent(p: float) -> str:
    """A probability as the talk writes it: 0.656 -> "65.6%", 0 -> "0%", 1 -> "100%"."""
    return f"{100 * p:.1f}".removesuffix(".0") + "%"


def a_percent(p: float) -> str:
    """ "a 12.3%", "an 80%", "an 11%": a percentage with its article, as it is read aloud."""
    text = percent(p)
    spoken_with_vowel = text.startswith("8") or text.split("%")[0].split(".")[0] in ("11", "18")
    return f"{'an' if spoken_with_vowel else 'a'} {text}"


def why_technical(action: ActionWords, q_value: float) -> str:
    """ "I moved to the east because it has a Q-value of -0.411." """
    return f"I {action.past} because it has a Q-value of {q_value:.3f}."


def why_human_like(action: ActionWords, p_success: float, goal: str) -> str:
    """ "I moved to the east because it has a 65.6% probability of reaching the goal." """
    return f"I {action.past} because it has {a_percent(p_success)} probability of {goal}."


def why_not_technical(action: ActionWords, q_value: float, chosen: ActionWords,
                      chosen_q_value: float) -> str:
    """ "I did not move to the east because it has a Q-value of -0.998, while moving south has
    a Q-value of -0.181." """
    return (f"I did not {action.base} because it has a Q-value of {q_value:.3f}, while "
            f"{chosen.gerund} has a Q-value of {chosen_q_value:.3f}.")


def why_not_counterfactual(action: ActionWords, p_success: float, chosen: ActionWords,
                           chosen_p_success: float, goal: str) -> str:
    """ "I did not move to the east because it has 0% probability of reaching the goal,
    instead moving south has 73.6% probability." """
    return (f"I did not {action.base} because it has {percent(p_success)} probability of "
            f"{goal}, instead {chosen.gerund} has {percent(chosen_p_success)} probability.")


def never_tried(action: ActionWords, where: str) -> str:
    """What the robot says when its memory holds no experience to explain with."""
    return (f"I never tried to {action.base} {where} while learning, so I cannot say how "
            "likely it is to succeed.")


def shown(p: float) -> float:
    """A probability as the sentences show it (0.1%), for comparing what the reader sees."""
    return round(float(p), 3)


def why_by_p(action: ActionWords, p_success: float, q_value: float, goal: str,
             others: list[tuple[ActionWords, float]]) -> str:
    """The talk's human-like "why", unless another tried action has a higher probability of
    success by this method: then the reason given is the Q-value, and the better one named.
    """
    better = [(words, p) for words, p in others if shown(p) > shown(p_success)]
    if not better:
        return why_human_like(action, p_success, goal)
    words, p = max(better, key=lambda item: item[1])
    return (f"I {action.past} because it has the highest Q-value ({q_value:.3f}); it has "
            f"{a_percent(p_success)} probability of {goal}, although {words.gerund} has "
            f"{percent(p)}.")


def why_not_by_p(alternative: ActionWords, p_other: float, q_other: float, goal: str,
                 chosen: ActionWords, p_chosen: float, q_chosen: float) -> str:
    """The talk's counterfactual "why not" where the chosen action is the likelier to
    succeed; otherwise it says that the choice was made by Q-value."""
    if shown(p_other) < shown(p_chosen):
        return why_not_counterfactual(alternative, p_other, chosen, p_chosen, goal)
    return (f"I did not {alternative.base} although it has {percent(p_other)} probability of "
            f"{goal}, against {percent(p_chosen)} for {chosen.gerund}: I chose by Q-value, "
            f"{q_chosen:.3f} for {chosen.gerund} and {q_other:.3f} for {alternative.gerund}.")


# -- pet robot (Castro-Gonzalez et al.) --------------------------------------------------------
# The pet robot of seed 002. Its preference choices are said in the talk's forms above, with
# "being stroked" as the success; its battery choices with the chance of making it back to the
# charger alive ("keeping me alive") and, where that chance does not decide, what the choice
# earns: at the lowest level the robot plays because the charger is out of reach (§IV-A).

PET_WORDS = {
    "play": ActionWords("play", "played", "playing on"),
    "charge": ActionWords("go to the charger", "went to the charger", "going to the charger"),
    "follow": ActionWords("follow the ball", "followed the ball", "following the ball"),
    "shake": ActionWords("shake the paw", "shook the paw", "shaking the paw"),
    "turn": ActionWords("turn to the sound", "turned to the sound", "turning to the sound"),
}
STROKED = "being stroked"


def battery_situation(battery: int, charging: bool, whose: str = "my") -> str:
    """ "with my battery at 2"; "at the charger, with your battery at 9" (``whose="your"``)."""
    return f"{'at the charger, ' if charging else ''}with {whose} battery at {battery}"


def behaviour_situation(running: str | None) -> str:
    """ "after turning to sound"; "to start with" when no behaviour was running."""
    return "to start with" if running is None else f"after {running}"


def survival_why(action: ActionWords, other: ActionWords, situation: str, p_action: float,
                 p_other: float, rewarded: bool) -> str:
    """Why the robot took ``action`` rather than ``other``, by their chances of keeping it
    alive (making it back to the charger) and, where those do not decide, by the reward.

    ``rewarded``: whether ``action`` is the one that earns a reward (playing).

    "I went to the charger because, with my battery at 2, playing on has only a 12% chance of
    keeping me alive, against 100% for going to the charger."
    """
    if round(p_action, 3) > round(p_other, 3):
        return (f"I {action.past} because, {situation}, {other.gerund} has only "
                f"{a_percent(p_other)} chance of keeping me alive, against {percent(p_action)} "
                f"for {action.gerund}.")
    if rewarded and round(p_other, 3) == 0:
        return (f"I {action.past} because, {situation}, I cannot reach the charger in time: "
                f"{other.gerund} has {a_percent(p_other)} chance of keeping me alive, so I "
                "play while I can.")
    if rewarded:
        return (f"I {action.past} because, {situation}, {action.gerund} still has "
                f"{a_percent(p_action)} chance of keeping me alive ({other.gerund}: "
                f"{percent(p_other)}), and only playing earns me a reward.")
    return (f"I {action.past} because my Q-values favour it, although, {situation}, "
            f"{other.gerund} has {a_percent(p_other)} chance of keeping me alive and "
            f"{action.gerund} {percent(p_action)}.")


def blocking_cost(action: ActionWords, situation: str, cost: float, unit: str) -> str:
    """The importance of an action as what losing it costs: "If I could not go to the
    charger with my battery at 2, I would expect 459 points of reward less (discounted)." """
    return (f"If I could not {action.base} {situation}, I would expect {cost:.0f} {unit} less "
            "(discounted).")
